"""Published modes and RMS ratios in ``targets`` (metric rms): parsing with located errors,
files of modes, the pairing (a published mode unpaired costs ln 2, shapes by partial MAC), and
the objective on the two-mass config, whose modes and ratios have closed forms."""

from __future__ import annotations

import copy

import numpy as np
import pytest
import yaml
from _helpers import CONFIGS

from tbmcal.app.fit_outputs import error_table
from tbmcal.app.fit_problem import build_problem
from tbmcal.calibration.metric_kinds import parse_targets
from tbmcal.calibration.modal_objective import UNPAIRED
from tbmcal.calibration.published_objective import PublishedObjective, partial_mac
from tbmcal.config import config_from_dict
from tbmcal.data import read_published_modes
from tbmcal.exceptions import ConfigError, DataError

TWO_MASS = yaml.safe_load((CONFIGS / "two_mass.yaml").read_text())


def _two_mass_modes() -> np.ndarray:
    """The two-mass config's natural frequencies (Hz), from its 2 × 2 eigenproblem."""
    m = np.diag([100.0, 50.0])
    k = np.array([[4.0e6 + 1.0e6, -1.0e6], [-1.0e6, 1.0e6]])
    w2 = np.linalg.eigvals(np.linalg.solve(m, k))
    return np.sort(np.sqrt(w2.real)) / (2 * np.pi)


def _config(targets: dict, **extra) -> dict:
    data = copy.deepcopy(TWO_MASS)
    data["targets"] = targets
    data["calibrate"] = {"parameters": {"k_link": {"bounds": [2e5, 5e6], "scale": "log"}}}
    data.update(extra)
    return data


def _error(targets) -> ConfigError:
    with pytest.raises(ConfigError) as info:
        parse_targets(targets)
    return info.value


@pytest.mark.parametrize(
    ("targets", "key", "words"),
    [
        ({"modes": [{"frequency_hz": -3}]}, "targets.modes[0].frequency_hz", "> 0"),
        ({"modes": [{"freq": 3}]}, "targets.modes[0].freq", "frequency_hz"),
        (
            {"modes": [{"frequency_hz": 3, "shape": {"a": "x"}}]},
            "targets.modes[0].shape.a",
            "number",
        ),
        ({"modes": [{"frequency_hz": 3, "shape": {"a": 0}}]}, "targets.modes[0].shape", "non-zero"),
        (
            {"modes": [{"frequency_hz": 3, "label": "a"}, {"frequency_hz": 4, "label": "a"}]},
            "targets.modes[1].label",
            "duplicate",
        ),
        ({"modes": []}, "targets.modes", "non-empty"),
        ({"ratios": [{"sensor": "a", "reference": "b"}]}, "targets.ratios[0]", "value"),
        (
            {"ratios": [{"sensor": "a", "reference": "b", "value": 0}]},
            "targets.ratios[0].value",
            "> 0",
        ),
        (
            {"ratios": [{"sensor": "a", "reference": "a", "value": 1}]},
            "targets.ratios[0].reference",
            "itself",
        ),
        ({"metric": "modal", "modes": [{"frequency_hz": 3}]}, "targets.modes", "metric rms"),
    ],
)
def test_bad_entries_name_the_key(targets, key, words):
    err = _error(targets)
    assert err.key == key and words in err.message, str(err)


def test_unknown_sensors_are_named_by_their_key():
    bad_ratio = {"ratios": [{"sensor": "head_x", "reference": "hed_x", "value": 0.5}]}
    with pytest.raises(ConfigError, match="did you mean 'head_x'") as info:
        build_problem(config_from_dict(_config(bad_ratio)))
    assert info.value.key == "targets.ratios[0].reference"
    bad_shape = {"modes": [{"frequency_hz": 20, "shape": {"nope": 1}}]}
    with pytest.raises(ConfigError) as info:
        build_problem(config_from_dict(_config(bad_shape)))
    assert info.value.key == "targets.modes[0].shape.nope"


def test_a_weight_may_name_a_mode_or_a_ratio():
    targets = {"modes": [{"frequency_hz": 20, "label": "sway"}],
               "ratios": [{"sensor": "frame_x", "reference": "head_x", "value": 0.5}],
               "weights": {"sway": 4.0, "frame_x/head_x": 2.0}}  # fmt: skip
    obj = build_problem(config_from_dict(_config(targets))).objective
    assert dict(zip(obj.labels, obj.weights, strict=True)) == {"frame_x/head_x": 2.0, "sway": 4.0}


def test_modes_from_yaml_and_csv_files(tmp_path):
    y = tmp_path / "modes.yaml"
    y.write_text("modes:\n  - {frequency_hz: 17.44, label: first}\n  - {frequency_hz: 19.23}\n")
    modes = read_published_modes(y)
    assert [(m.frequency_hz, m.label) for m in modes] == [(17.44, "first"), (19.23, "mode 2")]
    c = tmp_path / "modes.csv"
    c.write_text("frequency_hz,label,shape.head_x,shape.frame_x\n10.5,a,1.0,\n30,b,-0.5,1\n")
    modes = read_published_modes(c)
    assert modes[0].shape == {"head_x": 1.0} and modes[1].shape == {"head_x": -0.5, "frame_x": 1}
    bad = tmp_path / "bad.csv"
    bad.write_text("frequency_hz,damping\n10,0.02\n")
    with pytest.raises(DataError, match="unknown column 'damping'") as info:
        read_published_modes(bad)
    assert info.value.file == str(bad)
    neg = tmp_path / "neg.yaml"
    neg.write_text("- {frequency_hz: -1}\n")
    with pytest.raises(DataError) as info:
        read_published_modes(neg)
    assert info.value.key == "modes[0].frequency_hz" and info.value.file == str(neg)


def test_a_config_reads_its_modes_file(tmp_path):
    (tmp_path / "modes.yaml").write_text("modes:\n  - {frequency_hz: 20.0}\n")
    data = _config({"modes": "modes.yaml"})
    obj = build_problem(config_from_dict(data, base_dir=tmp_path)).objective
    assert obj.labels == ["mode 1"] and obj.measured.tolist() == [20.0]


def test_partial_mac_uses_only_the_named_sensors():
    model = np.array([[1.0, 2.0, 5.0], [1.0, -1.0, 0.0]])
    shapes = np.array([[2.0, 4.0, 0.0], [0.0, 0.0, 0.0]])
    given = np.array([[True, True, False], [False, False, False]])
    M = partial_mac(shapes, given, model)
    assert M[0, 0] == pytest.approx(1.0)  # same shape on the two named sensors
    assert M[0, 1] == pytest.approx((2 - 4) ** 2 / (20 * 2))
    assert np.all(M[1] == 1.0)  # no shape: frequency only


def test_modes_pair_to_the_model_and_an_extra_one_costs_ln2():
    f1, f2 = _two_mass_modes()
    targets = {"modes": [{"frequency_hz": 1.1 * f1}, {"frequency_hz": f2},
                         {"frequency_hz": 3 * f2, "label": "unmodelled"}],
               "error": "relative_abs_sum"}  # fmt: skip
    obj = build_problem(config_from_dict(_config(targets))).objective
    assert isinstance(obj, PublishedObjective)
    ev = obj.evaluate([{}])[0]
    assert ev.simulated[:2] == pytest.approx([f1, f2])
    assert np.isnan(ev.simulated[2]) and np.isnan(ev.errors[2])  # the third stays unpaired
    assert ev.errors[:2] == pytest.approx([1 / 1.1 - 1, 0.0], abs=1e-9)
    assert ev.objective == pytest.approx(np.log(1.1) + UNPAIRED)
    assert ev.residuals[2] == pytest.approx(UNPAIRED)


def test_ratios_with_published_rms_and_modes_only():
    """A ratio is scored from one simulation; modes alone need no excitation or simulation."""
    targets = {"units": "m/s2", "rms": {"head_x": 1.0},
               "ratios": [{"sensor": "frame_x", "reference": "head_x", "value": 0.5}],
               "modes": [{"frequency_hz": 20.0, "label": "first"}]}  # fmt: skip
    problem = build_problem(config_from_dict(_config(targets)))
    obj = problem.objective
    assert obj.kinds == ["rms", "ratio", "mode"]
    ev = obj.evaluate([{}])[0]
    y = obj._features([{}])[0]  # the RMS of head_x, frame_x from the same simulation
    assert ev.simulated[1] == pytest.approx(y[1] / y[0])
    assert ev.errors[1] == pytest.approx(y[1] / y[0] / 0.5 - 1)
    table = error_table(problem, ev, ev)
    assert table["units"].tolist() == ["m/s2", "ratio", "Hz"]
    assert table["sensor"].tolist() == ["head_x", "frame_x/head_x", "first"]
    assert np.isnan(table["mac_after"]).all()  # no shape given: no MAC
    data = _config({"modes": [{"frequency_hz": 20.0}]})
    del data["excitation"]
    only = build_problem(config_from_dict(data)).objective
    assert only._simulated == [] and only.evaluate([{}])[0].ok
    assert any("frequency alone" in n for n in only.identifiability_notes)
