"""``tbmcal check --expand`` prints an explicit model that *is* the template: same M, C, K,
same nonlinear springs, same simulated response (both built-in templates, through the CLI)."""

from __future__ import annotations

import numpy as np
import pytest
import yaml
from _helpers import CONFIGS, run_cli

from tbmcal.app.scenario import build_scenario
from tbmcal.config import load_config

pytestmark = pytest.mark.filterwarnings("ignore::tbmcal.exceptions.TimeStepWarning")

RTOL = 1e-12


@pytest.fixture(scope="module", params=["tbm_main_drive", "tbm_reduced"])
def pair(request, tmp_path_factory):
    """(template scenario, expanded scenario) of configs/<name>.yaml."""
    name = request.param
    path = CONFIGS / f"{name}.yaml"
    p = run_cli("check", "--expand", path)
    assert p.returncode == 0, p.stderr
    expanded = yaml.safe_load(p.stdout)
    assert set(expanded) == {"model"} and "template" not in expanded["model"]
    data = yaml.safe_load(path.read_text())
    assert data["model"]["template"] == name
    data["model"] = expanded["model"]
    out = tmp_path_factory.mktemp(name) / f"{name}_expanded.yaml"
    out.write_text(yaml.safe_dump(data, sort_keys=False))
    return build_scenario(load_config(path)), build_scenario(load_config(out))


def test_same_dofs_and_matrices(pair):
    tpl, exp = pair
    assert tpl.model.template and exp.model.template is None
    assert exp.model.dof_names == tpl.model.dof_names
    for a, b, what in zip(tpl.model.matrices(), exp.model.matrices(), "MCK", strict=True):
        scale = np.abs(a).max()
        np.testing.assert_allclose(b, a, rtol=RTOL, atol=RTOL * scale, err_msg=what)
    assert (exp.model.dt, exp.model.beta, exp.model.gamma) == (
        tpl.model.dt,
        tpl.model.beta,
        tpl.model.gamma,
    )
    assert exp.model.damping == tpl.model.damping


def test_same_nonlinear_springs(pair):
    tpl, exp = pair
    a, b = tpl.model.nonlinear_springs(), exp.model.nonlinear_springs()
    assert a.names == b.names
    for field in ("gauges", "k", "eps", "omega", "phase", "backlash"):
        np.testing.assert_allclose(getattr(b, field), getattr(a, field), rtol=RTOL, err_msg=field)
    np.testing.assert_allclose(b.error_series(tpl.t), a.error_series(tpl.t), rtol=RTOL, atol=1e-18)


def test_same_loads_sensors_and_response(pair):
    tpl, exp = pair
    np.testing.assert_array_equal(exp.t, tpl.t)
    assert [s.name for s in exp.sensors] == [s.name for s in tpl.sensors]
    assert [ld.label for ld in exp.loads] == [ld.label for ld in tpl.loads]
    ra, rb = tpl.solver().run(), exp.solver().run()
    assert ra.ok and rb.ok and ra.path == rb.path
    assert rb.names == ra.names
    scale = np.abs(ra.outputs).max(axis=1, keepdims=True)
    assert np.all(np.abs(rb.outputs - ra.outputs) <= 1e-9 * scale)
    rms_a = np.sqrt(np.mean(ra.outputs**2, axis=1))
    rms_b = np.sqrt(np.mean(rb.outputs**2, axis=1))
    np.testing.assert_allclose(rms_b, rms_a, rtol=1e-10)
