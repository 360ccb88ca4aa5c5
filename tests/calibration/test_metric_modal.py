"""Metric modal (tbmcal.calibration.metric_kinds.modal): its options and the modes its objective
identifies in a condition's logs."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest
from chain_logs import chain_response

from tbmcal.calibration.metric_kinds import MeasuredIO, parse_targets
from tbmcal.calibration.objective import Condition
from tbmcal.exceptions import ConfigError


def test_the_mode_of_a_single_mass_is_identified_at_its_frequency():
    t = parse_targets({"metric": "modal", "modal": {"band_hz": [1, 20]}})
    assert t.kind.model and t.band_hz == (1.0, 20.0) and not t.output_only
    assert not t.kind.wants_excitation()  # the logs' modes alone: no excitation entry needed
    fs, f0 = 100.0, 5.0
    force = np.random.default_rng(5).standard_normal(12000)
    y = chain_response((1.0,), ((2 * np.pi * f0) ** 2,), 0.02, fs, force)
    io = MeasuredIO((SimpleNamespace(name="a"),), y, (SimpleNamespace(),), force[None, :], fs,
                    t.band_hz)  # fmt: skip
    cond = Condition("run1", None, None, ["a"], None, fs, None, np.ones((1, 1)))
    obj = t.kind.build([cond], [io], t)
    assert obj.labels == ["mode 1"]
    assert obj.measured == pytest.approx([f0], rel=0.01)


def test_modal_options_are_checked():
    assert parse_targets({"metric": "modal", "modal": {"output_only": True}}).output_only
    with pytest.raises(ConfigError, match="targets.modal.output_only: expected true or false"):
        parse_targets({"metric": "modal", "modal": {"output_only": "yes"}})
    with pytest.raises(ConfigError, match="targets.modal.band_hz: upper edge 1 Hz must exceed"):
        parse_targets({"metric": "modal", "modal": {"band_hz": [5, 1]}})
