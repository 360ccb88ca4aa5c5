"""Independent generators of logs from structures richer than (or unlike) the fitted model.

None of them runs tbmcal's integrators: every response is the exact discretisation of the
continuous state-space model for an input that is linear between samples (first-order hold,
``scipy.signal.cont2discrete(..., method="foh")`` then ``scipy.signal.dlsim``), so it carries
neither Newmark's period error nor the exact kernel's chunking, and a bug in tbmcal's time
integration cannot cancel against the same bug in the data.

- :func:`write_torsion_building_log`: a 3-story shear building on a shake table whose floors
  also twist (x and θ per floor, the stories' stiffness centre off the mass centre), recorded
  by accelerometers off the centre line: the planar 3-DOF model of tbmcal has three of its
  modes, the logs show a fourth (the first torsional mode).
- :func:`write_template_field_log`: the reduced TBM template under one realisation of the
  cutting loads, nine accelerometers; M, K, the load columns and the sensor rows are taken from
  tbmcal's model assembly (what a user would assemble by hand), the modal damping and the time
  integration are computed here.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import scipy.linalg as sla
from scipy import signal

# ------------------------------------------------------------------------------ helpers


def _classical_damping(M: np.ndarray, K: np.ndarray, zeta: float) -> np.ndarray:
    """C with damping ratio ``zeta`` in every undamped mode of (K, M)."""
    w2, phi = sla.eigh(K, M)  # phi mass-normalised
    Mphi = M @ phi
    return (Mphi * (2.0 * zeta * np.sqrt(np.clip(w2, 0.0, None)))) @ Mphi.T


def _accelerations(M, C, K, B, S, D, u, fs) -> np.ndarray:
    """Sensor accelerations S·ẍ + D·u (n_sensors, nt) of M ẍ + C ẋ + K x = B u for inputs
    ``u`` (nt, n_inputs) sampled at ``fs``, exact for inputs linear between samples."""
    n = M.shape[0]
    Minv = np.linalg.inv(M)
    A = np.block([[np.zeros((n, n)), np.eye(n)], [-Minv @ K, -Minv @ C]])
    Bs = np.vstack([np.zeros((n, B.shape[1])), Minv @ B])
    Cout = S @ np.hstack([-Minv @ K, -Minv @ C])
    Dout = S @ Minv @ B + D
    Ad, Bd, Cd, Dd, _ = signal.cont2discrete((A, Bs, Cout, Dout), 1.0 / fs, method="foh")
    _, y, _ = signal.dlsim((Ad, Bd, Cd, Dd, 1.0 / fs), u)
    return np.atleast_2d(y.T)


def _noisy(acc: np.ndarray, noise: float, rng: np.random.Generator) -> np.ndarray:
    rms = np.sqrt(np.mean(acc**2, axis=1, keepdims=True))
    return acc + noise * rms * rng.standard_normal(acc.shape)


def _write_csv(path: Path, cols: dict[str, np.ndarray]) -> None:
    header = ",".join(cols)
    np.savetxt(path, np.column_stack(list(cols.values())), delimiter=",", header=header,
               comments="", fmt="%.10g")  # fmt: skip


# ------------------------------------------------------------------ the twisting building

#: lumped floor masses (kg) of the bench building (the shake-table model's, floor 1 .. roof)
BUILDING_MASSES = (0.234, 0.234, 0.179)
#: story stiffnesses (N/m) of three truths: sway modes near 8, 22-26 and 31-39 Hz
BUILDING_TRUTHS = (
    (2.9e3, 4.4e3, 3.4e3),
    (3.6e3, 3.0e3, 2.6e3),
    (2.4e3, 3.8e3, 4.2e3),
)
BUILDING_ZETA = 0.02


@dataclass(frozen=True)
class TorsionBuilding:
    """The richer truth: per floor x and θ; the story's stiffness centre ``eccentricity_m``
    off the floors' mass centre (all stories alike), torsional story stiffnesses about it
    ``kt`` (N·m/rad), floors' radius of gyration ``gyration_m``."""

    k: tuple[float, float, float]
    m: tuple[float, float, float] = BUILDING_MASSES
    kt: tuple[float, float, float] = (50.0, 300.0, 300.0)
    gyration_m: float = 0.1
    eccentricity_m: float = 0.015
    zeta: float = BUILDING_ZETA

    def matrices(self) -> tuple[np.ndarray, np.ndarray]:
        """M and K on DOFs (x1, θ1, x2, θ2, x3, θ3). Story i's walls resist
        Δx − e·Δθ (stiffness k_i, e the stiffness centre's offset) and twist about that
        centre (kt_i), so K_xθ = −k e and K_θθ = kt + k e² about the mass centre."""
        n = len(self.m)
        e = self.eccentricity_m
        M = np.diag([v for mi in self.m for v in (mi, mi * self.gyration_m**2)])
        K = np.zeros((2 * n, 2 * n))
        for i in range(n):
            ks = np.array(
                [[self.k[i], -self.k[i] * e], [-self.k[i] * e, self.kt[i] + self.k[i] * e**2]]
            )
            lo, hi = slice(2 * (i - 1), 2 * i), slice(2 * i, 2 * i + 2)
            K[hi, hi] += ks
            if i > 0:
                K[lo, lo] += ks
                K[lo, hi] -= ks
                K[hi, lo] -= ks
        return M, K

    def modes(self) -> tuple[np.ndarray, np.ndarray]:
        """Frequencies (Hz, ascending) and the share of each mode's kinetic energy in
        torsion (0: pure sway, 1: pure twist)."""
        M, K = self.matrices()
        w2, phi = sla.eigh(K, M)
        kin = phi * (M @ phi)
        return np.sqrt(w2) / (2 * np.pi), kin[1::2].sum(axis=0) / kin.sum(axis=0)

    def sway_frequencies(self) -> np.ndarray:
        """The sway-dominated frequencies (Hz), what a planar model can have."""
        f, tors = self.modes()
        return f[tors < 0.5]

    def torsion_frequencies(self) -> np.ndarray:
        """The torsion-dominated frequencies (Hz): modes a planar model cannot have."""
        f, tors = self.modes()
        return f[tors >= 0.5]


@dataclass(frozen=True)
class BuildingLog:
    path: Path
    truth: TorsionBuilding
    fs: float
    sensor_offset_m: float


def write_torsion_building_log(
    path: Path,
    truth: TorsionBuilding,
    *,
    seed: int = 0,
    fs: float = 200.0,
    duration_s: float = 40.0,
    noise: float = 0.03,
    sensor_offset_m: float = 0.1,
    table_rms: float = 1.0,
) -> BuildingLog:
    """Write ``time_s``, ``table`` (the table's x acceleration, m/s², logged clean as a shake
    table's own sensor is) and ``A1`` .. ``A3`` (each floor's x acceleration at a sensor
    ``sensor_offset_m`` off the mass centre, so it reads x − d·θ and sees the twist).

    The table's acceleration is white noise band-limited to 0.5-0.4·fs Hz. Relative motion
    obeys M ü + C u̇ + K u = −M r a_g (r: 1 on x, 0 on θ, the table does not twist); the floor
    sensors read the absolute acceleration ü + r a_g at their position, plus Gaussian noise of
    ``noise`` × each channel's RMS. Classical modal damping ζ on all six modes."""
    rng = np.random.default_rng(seed)
    nt = int(round(duration_s * fs)) + 1
    sos = signal.butter(4, [0.5, 0.4 * fs], "bandpass", fs=fs, output="sos")
    ag = signal.sosfiltfilt(sos, rng.standard_normal(nt))
    ag *= table_rms / np.sqrt(np.mean(ag**2))
    M, K = truth.matrices()
    C = _classical_damping(M, K, truth.zeta)
    n = len(truth.m)
    r = np.zeros(2 * n)
    r[0::2] = 1.0
    S = np.zeros((n, 2 * n))
    for i in range(n):
        S[i, 2 * i], S[i, 2 * i + 1] = 1.0, -sensor_offset_m
    B = (-M @ r)[:, None]
    D = (S @ r)[:, None]  # the absolute acceleration adds the table's
    acc = _noisy(_accelerations(M, C, K, B, S, D, ag[:, None], fs), noise, rng)
    cols = {"time_s": np.arange(nt) / fs, "table": ag}
    cols.update({f"A{i + 1}": a for i, a in enumerate(acc)})
    _write_csv(path, cols)
    return BuildingLog(Path(path), truth, fs, sensor_offset_m)


def building_config(
    log: BuildingLog,
    *,
    metric: str = "modal",
    optimizer: dict | None = None,
    seed: int = 1,
    uncertainty: dict | None = None,
) -> dict:
    """The planar 3-DOF shear model of the building over the moving table (x only): the
    table's channel as base excitation, the three floor channels as floor sensors, stiffness
    bounds 3e2-3e4 N/m (log; the default starts at their geometric middle, 3e3), damping known."""
    k0 = 3.0e3
    cfg = {
        "name": "twisting-building",
        "model": {
            "bodies": [
                {"name": f"f{i + 1}", "mass": float(mi), "dofs": ["x"]}
                for i, mi in enumerate(log.truth.m)
            ],
            "springs": [
                {"name": "k1", "between": ["f1.x", "ground"], "k": k0},
                {"name": "k2", "between": ["f1.x", "f2.x"], "k": k0},
                {"name": "k3", "between": ["f2.x", "f3.x"], "k": k0},
            ],
            "damping": {"modal_zeta": log.truth.zeta},
            "dt": 1.0 / log.fs,
            "integrator": "exact",
        },
        "excitation": [{"base": "x", "channel": "table"}],
        "measurement": {
            "file": str(log.path),
            "time_column": "time_s",
            "units": "m/s2",
            "segment": {"start_s": 2.0, "duration_s": 35.0},
            "warmup_s": 1.0,
            "filter": {"highpass_hz": 2.0, "lowpass_hz": 45.0},
        },
        "sensors": [
            {"name": f"floor{i + 1}_x", "channel": f"A{i + 1}", "dof": f"f{i + 1}.x"}
            for i in range(3)
        ],
        "targets": {"metric": metric, "error": "relative_rms"},
        "calibrate": {
            "parameters": {
                f"k{i + 1}": {"bounds": [3.0e2, 3.0e4], "scale": "log"} for i in range(3)
            },
            "seed": seed,
        },
    }
    return _pin(cfg, optimizer, uncertainty)


# ---------------------------------------------------------------- the template field case

#: the four stiffnesses the field case calibrates, at the template's defaults (N/m): ones the
#: cutting loads and the nine sensors determine (tests/realstruct/test_template_field.py)
TEMPLATE_DEFAULTS = {"k_adl1": 3.02e9, "k_hdl1": 1.40e9, "k_al1l2": 2.9e9, "k_vdl1": 1.40e9}
#: three truths: every one of the four off its default (factors). k_hdl1 and k_vdl1 keep the
#: shield's lateral modes at 25-29 Hz, where identification finds them (see the test)
TEMPLATE_TRUTHS = (
    {"k_adl1": 1.25, "k_hdl1": 0.8, "k_al1l2": 1.15, "k_vdl1": 1.1},
    {"k_adl1": 0.75, "k_hdl1": 0.7, "k_al1l2": 0.85, "k_vdl1": 0.9},
    {"k_adl1": 1.4, "k_hdl1": 1.15, "k_al1l2": 0.7, "k_vdl1": 0.75},
)
#: configs/tbm_reduced.yaml's four calibrated stiffnesses at their defaults: k_hl1l2's modes
#: (beam middle lateral / vertical) are hardly driven by the cutting loads
YAML_DEFAULTS = {"k_adl1": 3.02e9, "k_hdl1": 1.40e9, "k_al1l2": 2.9e9, "k_hl1l2": 1.44e9}
#: the first truth of YAML_DEFAULTS' four (factors)
YAML_TRUTH = {"k_adl1": 1.25, "k_hdl1": 0.8, "k_al1l2": 1.15, "k_hl1l2": 0.7}
TEMPLATE_SENSORS = (
    "cutterhead.x", "cutterhead.y", "cutterhead.z",
    "shield.x", "shield.y", "shield.z",
    "beam_front.x", "beam_front.y", "beam_front.z",
)  # fmt: skip
TEMPLATE_ZETA = 0.02


def template_truth(i: int) -> dict[str, float]:
    """Truth ``i``: the four stiffnesses (N/m)."""
    return {k: TEMPLATE_DEFAULTS[k] * f for k, f in TEMPLATE_TRUTHS[i].items()}


def yaml_truth() -> dict[str, float]:
    """configs/tbm_reduced.yaml's four stiffnesses (N/m), each off its default."""
    return {k: YAML_DEFAULTS[k] * f for k, f in YAML_TRUTH.items()}


def template_model_section(parameters: dict[str, float] | None = None) -> dict:
    """configs/tbm_reduced.yaml's model: the reduced template with its parameters."""
    return {
        "template": "tbm_reduced",
        "parameters": {
            **YAML_DEFAULTS,
            **TEMPLATE_DEFAULTS,
            "modal_zeta": TEMPLATE_ZETA,
            **(parameters or {}),
        },
        "dt": 0.005,
        "integrator": "exact",
    }


def cutting_excitation(seed: int) -> list[dict]:
    """configs/tbm_reduced.yaml's cutting loads, realisation ``seed``."""
    return [
        {
            "generator": "cutterhead_loads",
            "mode": "cutters",
            "penetration_mm": 5,
            "rpm": 5,
            "seed": int(seed),
            "rock": {"ucs_mpa": 100, "tensile_mpa": 8},
            "components": ["x", "y", "z", "rx", "ry"],
            "motors": 0,
        }
    ]


def _sensor_name(dof: str) -> str:
    body, d = dof.split(".")
    return f"{body}_{'axial' if d == 'z' else d}"


@dataclass(frozen=True)
class TemplateLog:
    path: Path
    truth: dict[str, float]
    frequencies_hz: np.ndarray
    fs: float
    duration_s: float


def write_template_field_log(
    path: Path,
    truth: dict[str, float],
    *,
    load_seed: int,
    noise_seed: int = 0,
    fs: float = 200.0,
    duration_s: float = 60.0,
    noise: float = 0.05,
) -> TemplateLog:
    """Write ``time_s`` and the nine accelerations (m/s², columns named like the sensors) of
    the reduced template with stiffnesses ``truth`` under the cutting loads of realisation
    ``load_seed``, sampled at ``fs`` with Gaussian noise of ``noise`` × each channel's RMS.

    From tbmcal: the template's M and K at ``truth`` (model assembly), the load columns, the
    generated load series (the generator is the excitation, as a real machine's cutting is),
    and the sensor rows. Here: classical damping ζ = 0.02 on every mode, and the response, the
    exact first-order-hold discretisation at the log's own step of the loads sampled there.
    The loads are not written: the fit does not know them."""
    from tbmcal.app.scenario import build_scenario
    from tbmcal.config.schema import config_from_dict
    from tbmcal.simulation.excitation import load_matrix, load_series
    from tbmcal.simulation.sensors import output_matrices

    data = {
        "name": "template-truth",
        "model": {**template_model_section(truth), "duration_s": float(duration_s)},
        "excitation": cutting_excitation(load_seed),
        "sensors": [{"name": _sensor_name(d), "dof": d} for d in TEMPLATE_SENSORS],
    }
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        sc = build_scenario(config_from_dict(data, base_dir=Path(path).parent))
    model = sc.model
    K, C_springs = model.stiffness_damping()
    M = np.diag(model.mass_diagonal())
    C = C_springs + _classical_damping(M, K, TEMPLATE_ZETA)
    B = load_matrix(model, sc.loads, 1.0)
    S, _, D = output_matrices(model, sc.sensors, sc.loads)
    t = np.arange(int(round(duration_s * fs)) + 1) / fs
    u = load_series(sc.loads, t)
    acc = _noisy(_accelerations(M, C, K, B, S, D, u, fs), noise, np.random.default_rng(noise_seed))
    cols = {"time_s": t}
    cols.update({s.name: a for s, a in zip(sc.sensors, acc, strict=True)})
    _write_csv(path, cols)
    w2 = sla.eigh(K, M, eigvals_only=True)
    return TemplateLog(Path(path), dict(truth), np.sqrt(np.clip(w2, 0, None)) / (2 * np.pi), fs,
                       float(t[-1]))  # fmt: skip


def template_config(
    log: TemplateLog,
    *,
    load_seed: int,
    optimizer: dict | None = None,
    uncertainty: dict | None = None,
    seed: int = 1,
    band_hz: tuple[float, float] = (8.0, 50.0),
    calibrated: dict[str, float] | None = None,
) -> dict:
    """The field config: the template at its defaults, the cutting loads of realisation
    ``load_seed`` (not the log's; the loads are not measured), the nine sensors, output-only
    ``modal`` over ``band_hz``, the stiffnesses ``calibrated`` (name: default; default
    TEMPLATE_DEFAULTS) bounded a factor 2 around their defaults."""
    cfg = {
        "name": "template-field",
        "model": template_model_section(),
        "excitation": cutting_excitation(load_seed),
        "measurement": {
            "file": str(log.path),
            "time_column": "time_s",
            "units": "m/s2",
            "segment": {"start_s": 1.0, "duration_s": log.duration_s - 1.0},
            "filter": {"highpass_hz": float(band_hz[0]), "lowpass_hz": float(band_hz[1])},
        },
        "sensors": [
            {"name": _sensor_name(d), "channel": _sensor_name(d), "dof": d}
            for d in TEMPLATE_SENSORS
        ],
        "targets": {
            "metric": "modal",
            "error": "relative_rms",
            "modal": {"output_only": True, "band_hz": [float(band_hz[0]), float(band_hz[1])]},
        },
        "calibrate": {
            "parameters": {
                k: {"bounds": [v / 2.0, v * 2.0], "scale": "log"}
                for k, v in (calibrated or TEMPLATE_DEFAULTS).items()
            },
            "seed": seed,
        },
    }
    return _pin(cfg, optimizer, uncertainty)


def _pin(cfg: dict, optimizer: dict | None, uncertainty: dict | None) -> dict:
    """cfg with the optimizer and uncertainty method the test pins (where given)."""
    if optimizer:
        cfg["calibrate"]["optimizer"] = optimizer
    if uncertainty:
        cfg["calibrate"]["uncertainty"] = uncertainty
    return cfg
