"""The gear mesh of ``tbm_main_drive`` made visible (docs/templates.md, "Gear mesh").

What the physics says, checked on the shipped reference config at a converged step:

- the mesh-stiffness variation and the profile error put a spectral line at the mesh frequency
  f_m = 174 × 5 rpm / 60 = 14.5 Hz (and 2 f_m) into the mesh deflection and the pinion; the line
  goes when they are off, and the stiffness part needs a transmitted load (ε·k·δ₀);
- the transmission error is taken up by the soft surroundings of the stiff mesh;
- with 174 teeth on 8 pinions 45° apart (21.75 teeth: a quarter pitch) the eight mesh forces
  cancel at the ring in torque and in-plane force, so the line stays in the drive train; 6
  pinions (174 = 6 × 29, meshes in phase) put it into the ring and cutterhead torsion, 7 pinions
  (175 = 7 × 25) into the support shell's lateral vibration;
- a loaded mesh stays on its drive flank: the clearance only shifts it statically; an unloaded
  drive rattles in the clearance, with impacts, more time free the wider the clearance;
- the drive-train figures are of the order of [A] fig. 8 (sources: docs/references.md).

Step: 2.5e-4 s. The f_m line is already right at the shipped 5 ms (tested below); the
contact-loss fractions change by < 0.5 % from 1.25e-3 to 6.25e-5 s, but the impacts (contact
closing on the 0.4–1.2 kHz pinion modes) need 2.5e-4 s or finer: at 5 ms the unloaded drive's
crest factor is 3.4 against 12 converged. 14 s runs, the first 2 s (load
ramp, start-up) left out, so the 12 s window holds 174 mesh periods (f_m and 2 f_m fall on DFT
bins) and one period of the ring's run-out (0.083 Hz).
"""

from __future__ import annotations

import copy
import functools
import math

import numpy as np
import pytest
from _helpers import CONFIGS

from tbmcal.app.scenario import build_scenario
from tbmcal.config import load_config
from tbmcal.model import formulas
from tbmcal.model.templates.main_drive import MAIN_DRIVE_PARAMS, mesh_gauge

pytestmark = pytest.mark.filterwarnings("ignore::tbmcal.exceptions.TimeStepWarning")

DT = 2.5e-4
DURATION = 14.0
SETTLE = 2.0
P = {n: p.default for n, p in MAIN_DRIVE_PARAMS.items()}
F_MESH = P["ring_teeth"] * P["rpm"] / 60.0  # 14.5 Hz
_, R_BR = formulas.gear_geometry(P["ring_teeth"], P["module_m"], P["pressure_angle_deg"])
_, R_BP = formulas.gear_geometry(P["pinion_teeth"], P["module_m"], P["pressure_angle_deg"])
MESH_OFF = {"mesh_eps": 0.0, "mesh_error_profile_m": 0.0}
# [A] fig. 8, reference machine under field loads
A_PINION_RADIAL = (1.0e-5, 2.5e-5)  # m
A_PINION_TORSION = 4.5e-3  # rad, peak
A_RING_AMPLITUDE = 2.1e-6  # rad
# The drive-train stiffnesses behind these figures (pinion bearings, shaft and reducer, flange)
# are engineering estimates, as are [A]'s (unpublished); a factor 3 either way covers them.
FACTOR = 3.0


def _mesh_1_gauge() -> dict[str, float]:
    g = mesh_gauge(P["pinion_azimuth_offset_deg"], P["pressure_angle_deg"], R_BP, R_BR, True)
    return {f"pinion_1.{d}": g[f"p.{d}"] for d in ("x", "y", "rz")} | {
        f"ring.{d}": g[f"r.{d}"] for d in ("x", "y", "rz")
    }


EXTRA_SENSORS = [
    # deformation along the line of action of mesh 1 (m), backlash included
    {"name": "mesh_1", "gauge": _mesh_1_gauge(), "quantity": "displacement"},
    # elastic twist of the pinion against its motor, at the pinion (rad)
    {
        "name": "shaft_1_twist",
        "gauge": {"motor_1.rz": 1.0 / P["reducer_ratio"], "pinion_1.rz": -1.0},
        "quantity": "displacement",
    },
    # elastic twist of the cutterhead-ring flange (rad)
    {
        "name": "flange_twist",
        "gauge": {"cutterhead.rz": 1.0, "ring.rz": -1.0},
        "quantity": "displacement",
    },
    {"name": "pinion_1_rz_acc", "dof": "pinion_1.rz"},
    {"name": "ring_rz_acc", "dof": "ring.rz"},
]


@functools.cache
def _run(params: tuple = (), include_mean: bool = True, dt: float = DT) -> dict[str, np.ndarray]:
    """Steady-state outputs (t >= SETTLE) of configs/tbm_main_drive.yaml at step dt with
    template parameters ``params`` and the config's own sensors plus EXTRA_SENSORS; key "t"
    the time."""
    cfg = load_config(CONFIGS / "tbm_main_drive.yaml")
    data = copy.deepcopy(cfg.data)
    data["model"]["dt"] = dt
    data["model"]["duration_s"] = DURATION
    data["model"]["parameters"].update(dict(params))
    exc = data["excitation"][0]
    exc["motors"] = data["model"]["parameters"].get("n_pinions", P["n_pinions"])
    exc["include_mean"] = include_mean
    data["sensors"] = data["sensors"] + EXTRA_SENSORS
    res = build_scenario(cfg.with_data(data), check=False).solver().run()
    assert res.ok, res.message
    keep = res.time >= SETTLE - 1e-9
    out = {name: res.output(name)[keep] for name in res.names}
    out["t"] = res.time[keep]
    return out


def run(include_mean: bool = True, dt: float = DT, **params) -> dict[str, np.ndarray]:
    return _run(tuple(sorted(params.items())), include_mean, dt)


def amplitude(t: np.ndarray, y: np.ndarray, f: float) -> float:
    """Amplitude of the sinusoid at f (Hz) in y (f on a DFT bin of the window)."""
    return float(2.0 * abs(np.mean((y - y.mean()) * np.exp(-2j * np.pi * f * t))))


def floor(t: np.ndarray, y: np.ndarray, f: float, width: float = 3.0) -> float:
    """The broadband level about f: median amplitude (as :func:`amplitude`) of the DFT bins
    within ``width`` Hz of f, the 0.5 Hz around it left out."""
    spec = 2.0 * np.abs(np.fft.rfft(y - y.mean())) / y.size
    freq = np.fft.rfftfreq(y.size, t[1] - t[0])
    near = (np.abs(freq - f) < width) & (np.abs(freq - f) > 0.5)
    return float(np.median(spec[near]))


def line_to_floor(t: np.ndarray, y: np.ndarray, f: float) -> float:
    """Amplitude at f over the floor about it: about 1 for a flat broadband spectrum (a few on
    a resonance), >> 1 for a spectral line."""
    return amplitude(t, y, f) / floor(t, y, f)


def mean_mesh_deflection() -> float:
    """Static deformation δ₀ (m) of one loaded mesh: mean load torque / (n·r_br·k_m), the mean
    torque from [A] table 4's RMS at 5 mm/rev and the generator's 3 % torque fluctuation."""
    from tbmcal.simulation.loads import table4_rms

    torque = table4_rms(5.0)["torque_knm"] * 1e3 / math.sqrt(1.0 + 0.03**2)
    return torque / (P["n_pinions"] * R_BR * P["k_mesh"])


def test_the_config_reads_the_drive_train():
    names = set(run())
    assert {"pinion_1_radial", "pinion_1_torsion", "ring_torsion", "cutterhead_torsion"} <= names


def test_mesh_line_in_the_mesh_and_pinion_gone_without_mesh_variation():
    """Off, the f_m bin holds only the broadband response (f_m = 14.5 Hz lies between the
    13.4 Hz lateral and the 15.0 Hz cutterhead-torsion modes, so a few times the floor)."""
    on, off = run(), run(**MESH_OFF)
    t = on["t"]
    assert line_to_floor(t, on["mesh_1"], F_MESH) > 8.0
    assert amplitude(t, on["mesh_1"], F_MESH) > 5.0 * amplitude(t, off["mesh_1"], F_MESH)
    for name in ("mesh_1", "pinion_1_radial", "shaft_1_twist", "pinion_1_rz_acc"):
        # the mesh's own part (same loads: on − off) stands well above the broadband floor
        line = amplitude(t, on[name] - off[name], F_MESH)
        assert line > 3.0 * floor(t, off[name], F_MESH), name
    # the harmonic: stiffness variation × (profile error, response at f_m)
    line = amplitude(t, on["mesh_1"] - off["mesh_1"], 2 * F_MESH)
    assert line > 3.0 * floor(t, off["mesh_1"], 2 * F_MESH)


def test_mesh_line_at_the_shipped_step():
    """f_m = 14.5 Hz is 14 steps per period at 5 ms (ω·dt = 0.46, Newmark period error 1.8 %;
    the mesh acts quasi-statically, its own modes being far above), so the shipped step shows
    the line: its amplitude within 3 % of the converged one."""
    fine = run(), run(**MESH_OFF)
    coarse = run(dt=0.005), run(dt=0.005, **MESH_OFF)
    for name in ("mesh_1", "pinion_1_torsion", "pinion_1_radial"):
        lines = [amplitude(r[0]["t"], r[0][name] - r[1][name], F_MESH) for r in (fine, coarse)]
        assert lines[1] == pytest.approx(lines[0], rel=0.03), name


def test_stiffness_variation_needs_a_transmitted_load():
    """k(t)·δ: the parametric excitation is ε·k·δ₀, nothing in an unloaded, clearance-free mesh."""
    only_eps = {"mesh_error_profile_m": 0.0, "backlash_m": 0.0}
    loaded, unloaded = run(**only_eps), run(include_mean=False, **only_eps)
    t = loaded["t"]
    assert line_to_floor(t, loaded["mesh_1"], F_MESH) > 8.0
    assert amplitude(t, loaded["mesh_1"], F_MESH) > 4.0 * amplitude(t, unloaded["mesh_1"], F_MESH)


def test_transmission_error_taken_up_by_the_soft_surroundings():
    """The mesh (4e9 N/m) is stiffer than what holds the pinion along the line of action
    (bearings 2e9 N/m in series with the shaft, 1.24e7 N·m/rad / r_bp² = 5.9e8 N/m), so the
    deflection line is most of the transmission error TE = |ε·δ₀ + i·e_profile| (cos and sin
    of the same phase): TE·k_m/(k_m + k_s), between TE/2 and TE."""
    on, off = run(), run(**MESH_OFF)
    line = amplitude(on["t"], on["mesh_1"] - off["mesh_1"], F_MESH)
    te = math.hypot(P["mesh_eps"] * mean_mesh_deflection(), P["mesh_error_profile_m"])
    assert 0.5 * te < line < te


def test_quarter_pitch_stagger_keeps_the_line_in_the_drive_train():
    """Mesh i lags by z_r·φ_i: 174 × 45° = 21.75 teeth, phases 90° apart, so the eight mesh
    forces at f_m sum to zero in torque (Σ e^{i z φ_i} = 0) and in-plane force
    (Σ e^{i(z ± 1) φ_i} = 0). In phase (6 pinions, 174 = 6 × 29) they twist the ring and
    cutterhead; with 7 (175 = 7 × 25) a net rotating radial force shakes the shell."""

    def line(n: int, name: str) -> float:
        on, off = run(n_pinions=n), run(n_pinions=n, **MESH_OFF)
        return amplitude(on["t"], on[name] - off[name], F_MESH)

    pinion_8 = line(8, "pinion_1_torsion")
    assert pinion_8 > 1e-5
    for name in ("ring_torsion", "cutterhead_torsion"):
        assert line(8, name) < 0.05 * pinion_8 * R_BP / R_BR, name
        assert line(6, name) > 100.0 * line(8, name), name
    for name in ("shield_x", "shield_y", "beam_front_x", "cutterhead_x"):
        assert line(7, name) > 100.0 * line(8, name), name
    for name in ("cutterhead_axial", "shield_axial", "beam_front_axial"):
        assert line(8, name) < 1e-9, name  # spur gears: no axial mesh force


def test_loaded_mesh_stays_on_its_flank_backlash_only_offsets_it():
    """Mean mesh force T/(n·r_br) = 1.9e5 N: the mesh sits at δ = b + δ₀ and leaves the drive
    flank only briefly, so the clearance does not change any structural sensor."""
    b = P["backlash_m"]
    with_b, without = run(), run(backlash_m=0.0)
    d = with_b["mesh_1"]
    assert np.mean(d) - b == pytest.approx(mean_mesh_deflection(), rel=0.05)
    assert np.mean(np.abs(d) < b) < 0.1  # time out of contact (3 % at seed 1)
    assert np.all(d > -b)  # never on the back flank
    for name in ("cutterhead_x", "cutterhead_y", "cutterhead_axial", "shield_x", "beam_front_x"):
        rms_b, rms_0 = np.std(with_b[name]), np.std(without[name])
        assert rms_b == pytest.approx(rms_0, rel=1e-3), name


CLEARANCES = (0.0, 1e-5, 5e-5, 1e-4, 2.5e-4)


def test_clearance_sweep_unloaded_drive_rattles():
    """Without the mean torque (drive turning, not boring) the mesh force crosses zero: with a
    clearance the pinion flies across it, longer the wider it is, and hits the flanks."""
    runs = [run(include_mean=False, backlash_m=b) for b in CLEARANCES]
    free = [float(np.mean(np.abs(r["mesh_1"]) < b)) for r, b in zip(runs, CLEARANCES, strict=True)]
    span = [float(np.ptp(r["mesh_1"])) for r in runs]
    crest = [
        float(np.max(np.abs(r["pinion_1_rz_acc"])) / np.std(r["pinion_1_rz_acc"])) for r in runs
    ]
    ring = [float(np.std(r["ring_rz_acc"])) for r in runs]
    assert free[0] == 0.0
    assert all(a < b for a, b in zip(free, free[1:], strict=False)), free
    assert free[-1] > 0.5
    assert all(s > 2 * b for s, b in zip(span, CLEARANCES, strict=True))  # flank to flank
    assert all(a < b for a, b in zip(span, span[1:], strict=False)), span
    # impacts: Gaussian-like without clearance, spikes with it, felt at the ring
    assert crest[0] < 5.0
    assert min(crest[1:]) > 7.0, crest
    assert min(ring[1:]) > 1.5 * ring[0], ring


def test_drive_train_of_the_order_of_A_fig_8():
    """[A] fig. 8 (field loads): pinion radial 1e-5 to 2.5e-5 m, pinion torsion up to 4.5e-3
    rad, ring torsion amplitude ~2.1e-6 rad; within FACTOR. The ring's and cutterhead's absolute
    torsion carry the drive train's rigid rotation under speed control (1 Hz), which [A]'s does
    not: their elastic twist is what compares."""
    r = run()
    radial = np.abs(r["pinion_1_radial"])
    lo, hi = A_PINION_RADIAL
    assert lo / FACTOR < radial.min() and radial.max() < FACTOR * hi
    assert math.sqrt(lo * hi) / FACTOR < radial.mean() < FACTOR * math.sqrt(lo * hi)
    for name in ("pinion_1_torsion", "shaft_1_twist"):
        peak = float(np.max(np.abs(r[name])))
        assert A_PINION_TORSION / FACTOR < peak < FACTOR * A_PINION_TORSION, name
    twist = float(np.std(r["flange_twist"]))
    assert A_RING_AMPLITUDE / FACTOR < twist < FACTOR * A_RING_AMPLITUDE
    rigid = r["ring_torsion"]
    assert np.std(rigid - r["cutterhead_torsion"]) < 0.05 * np.std(rigid)
