"""Synthesised cutterhead loads: the ``cutterhead_loads`` excitation generator.

``generate_loads(spec, t)`` maps DOF names (``cutterhead.x`` … ``cutterhead.rz``,
``motor_1.rz`` …) to force (N) and moment (N·m) series on the uniform time grid ``t`` (s),
deterministic for a given ``seed``. Two modes (docs/templates.md, "Cutterhead loads"):

- ``cutters`` (default): every disc cutter of a layout gets its CSM force (Rostami, [E]) from
  the rock strength and the penetration, a band-limited chipping fluctuation and occasional
  impacts; the cutters turn at ``rpm`` and their forces are summed into Fx, Fy, Fz, Mx, My and
  the torque about the axis. Composite (soft/hard) faces are supported.
- ``statistical``: mean + broadband (0.2–80 Hz) fluctuation + a periodic part at the rotation
  frequency, scaled to RMS levels ([A] table 4 at the penetration, the torque law
  T_L = 212.9·p + 1659 kN·m, or the user's values).

Both modes synthesise on the generator's own time grid (:func:`own_grid`: a rate set by the
band, whole seconds), and the model grid samples it: the same seed and parameters give the same
load history at any model step (only content above the model grid's Nyquist frequency, which it
cannot carry, is left out).

``generate_impacts(spec, t)`` (the ``actuator_impacts`` generator) gives the impact loads of
hydraulic actuators striking the cutterhead, as on a test bed: an axial and a horizontal
actuator, each with its own peak force, calibratable as ``impact_axial_kn`` and
``impact_horizontal_kn`` (:func:`impact_levels`).

Sign convention (forces *on the cutterhead*, right-handed x lateral, y vertical, z axial in the
tunnelling direction; the cutterhead turns in +rz): the rock pushes the head back, so the
axial force is negative (−z); each cutter's rolling force opposes its motion, so the load
torque about z is negative; the motors drive in +rz (the internal ring gear and the pinions
turn the same way), and their mean torque balances the load torque through the gear train.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

import numpy as np

from .._validate import as_float, as_int, as_str, check_keys
from ..exceptions import ConfigError

COMPONENTS = ("x", "y", "z", "rx", "ry", "rz")

#: [A] table 4, class II rock: penetration (mm/rev) → RMS of torque (kN·m), axial (kN), lateral
#: (kN), longitudinal (kN), lateral overturning (kN·m), longitudinal overturning (kN·m).
TABLE4 = np.array(
    [
        [3, 2.28e3, 4.49e3, 110.53, 135.74, 1.39e3, 1.39e3],
        [4, 2.49e3, 4.90e3, 117.62, 135.06, 1.51e3, 1.53e3],
        [5, 2.71e3, 5.31e3, 121.68, 138.04, 1.63e3, 1.66e3],
        [6, 2.92e3, 5.73e3, 138.42, 142.67, 1.76e3, 1.78e3],
        [7, 3.13e3, 6.15e3, 140.24, 155.72, 1.89e3, 1.93e3],
    ]
)
#: rms keys of the statistical mode, in the column order of TABLE4, with their DOF and unit
#: factor to SI. "lateral" overturning is the moment about the vertical axis (My), the
#: "longitudinal" one about the lateral axis (Mx).
RMS_KEYS = {
    "torque_knm": ("rz", 1e3),
    "axial_kn": ("z", 1e3),
    "lateral_kn": ("x", 1e3),
    "vertical_kn": ("y", 1e3),
    "overturning_y_knm": ("ry", 1e3),
    "overturning_x_knm": ("rx", 1e3),
}
TORQUE_LAW = (212.9, 1659.0)  # [A] eq. 9: T_L = a·p + b, kN·m with p in mm/rev
#: the generator's own grid runs at (a power of two at or above) this many times the band's
#: upper edge, independent of the model step (own_grid)
OWN_RATE_FACTOR = 16.0
#: the highest band edge the generator synthesises (its own grid then runs at 8192 Hz)
MAX_BAND_HZ = 500.0

COMMON_KEYS = (
    "generator",
    "mode",
    "penetration_mm",
    "rpm",
    "seed",
    "body",
    "components",
    "motors",
    "motor_dofs",
    "ring_teeth",
    "pinion_teeth",
    "reducer_ratio",
    "gear_efficiency",
    "motor_balance",
    "motor_ripple",
    "load_scale",
    "include_mean",
    "ramp_s",
    "band_hz",
)
CUTTER_KEYS = ("rock", "layout", "cutter", "fluctuation", "impacts", "composite", "face_offset_m")
STAT_KEYS = ("rms", "torque_law", "fluctuation", "periodic_share")
ROCK_KEYS = ("ucs_mpa", "tensile_mpa")
LAYOUT_KEYS = ("count", "face_radius_m", "arms", "twist_deg", "radii_m", "angles_deg")
CUTTER_GEOM_KEYS = ("radius_m", "tip_width_m", "spacing_m", "c", "psi")
IMPACT_KEYS = ("rate_hz", "factor", "duration_s")
COMPOSITE_KEYS = (
    "interface_m",
    "soft_share",
    "direction_deg",
    "soft_ucs_mpa",
    "soft_tensile_mpa",
    "hard_coefficient",
)

# defaults: class II rock (BQ 451-550, UCS ~100 MPa), 19-inch cutters, 8.53 m head
DEFAULT_ROCK = {"ucs_mpa": 100.0, "tensile_mpa": 8.0}
DEFAULT_CUTTER = {"radius_m": 0.2413, "tip_width_m": 0.019, "c": 2.12, "psi": 0.2}
DEFAULT_LAYOUT = {"count": 55, "face_radius_m": 4.265, "arms": 6, "twist_deg": 30.0}


def csm_forces(
    ucs: float,
    tensile: float,
    penetration: float,
    radius: float,
    tip_width: float,
    spacing: float,
    c: float = 2.12,
    psi: float = 0.2,
) -> tuple[float, float, float]:
    """CSM cutter forces (total, normal, rolling) in N ([E], after Rostami; docs/references.md).

    SI inputs: UCS σ_c and tensile strength σ_t in Pa, penetration p, cutter radius R, tip
    width T and spacing S in m. φ = arccos((R − p)/R); P0 = C·(S·σ_c²·σ_t/(φ·sqrt(R·T)))^(1/3);
    F_t = P0·φ·R·T/(1 + ψ); F_n = F_t·cos(φ/2); F_r = F_t·sin(φ/2).
    """
    phi = math.acos((radius - penetration) / radius)
    p0 = c * (spacing * ucs**2 * tensile / (phi * math.sqrt(radius * tip_width))) ** (1.0 / 3.0)
    ft = p0 * phi * radius * tip_width / (1.0 + psi)
    return ft, ft * math.cos(phi / 2.0), ft * math.sin(phi / 2.0)


def table4_rms(penetration_mm: float) -> dict[str, float]:
    """[A] table 4 interpolated linearly at ``penetration_mm`` (3–7), keyed like ``rms``."""
    return {
        k: float(np.interp(penetration_mm, TABLE4[:, 0], TABLE4[:, j + 1]))
        for j, k in enumerate(
            (
                "torque_knm",
                "axial_kn",
                "lateral_kn",
                "vertical_kn",
                "overturning_y_knm",
                "overturning_x_knm",
            )
        )
    }


def gear_ratio(spec: Mapping[str, Any], key: str) -> float:
    """Cutterhead torque per unit motor torque: reducer × ring/pinion teeth × efficiency."""
    zr = as_int(spec.get("ring_teeth", 174), f"{key}.ring_teeth", minimum=1)
    zp = as_int(spec.get("pinion_teeth", 14), f"{key}.pinion_teeth", minimum=1)
    red = as_float(spec.get("reducer_ratio", 22.0), f"{key}.reducer_ratio", positive=True)
    eta = as_float(spec.get("gear_efficiency", 1.0), f"{key}.gear_efficiency", positive=True)
    if eta > 1:
        raise ConfigError(f"must be <= 1, found {eta}", key=f"{key}.gear_efficiency")
    return red * zr / zp * eta


def generate_loads(
    spec: Mapping[str, Any], t: np.ndarray, *, key: str = "excitation[0]"
) -> dict[str, np.ndarray]:
    """Cutterhead (and motor) loads on the time grid ``t`` (s): DOF name → series (N, N·m),
    the linear interpolant of :func:`generate_loads_own` at ``t``.

    ``spec`` keys: see docs/templates.md ("Cutterhead loads"). Raises ConfigError naming
    ``<key>.<field>`` for a bad spec.
    """
    times, own = generate_loads_own(spec, t, key=key)
    return {d: np.interp(t, times, v) for d, v in own.items()}


def generate_loads_own(
    spec: Mapping[str, Any], t: np.ndarray, *, key: str = "excitation[0]"
) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    """The loads of :func:`generate_loads` on the generator's own grid (:func:`own_grid`,
    from t[0] to the first sample at or after t[-1]): (times (s), DOF name → series). The
    exact integrator takes them at this resolution (a 5 ms model grid would drop the 60-80 Hz
    content of the default band)."""
    if not isinstance(spec, Mapping):
        raise ConfigError(f"expected a mapping, found {spec!r}", key=key)
    mode = as_str(spec.get("mode", "cutters"), f"{key}.mode")
    if mode not in ("cutters", "statistical"):
        raise ConfigError(f"unknown mode '{mode}'; valid: cutters, statistical", key=f"{key}.mode")
    check_keys(spec, key, COMMON_KEYS + (CUTTER_KEYS if mode == "cutters" else STAT_KEYS))
    t = np.asarray(t, dtype=float)
    if t.ndim != 1 or t.size < 4:
        raise ValueError(f"the time grid needs at least 4 samples, found shape {t.shape}")
    dt = float(t[1] - t[0])
    if dt <= 0 or not np.allclose(np.diff(t), dt, rtol=1e-6, atol=1e-12):
        raise ValueError("the time grid must be uniform and increasing")

    p_mm = as_float(spec.get("penetration_mm", 5.0), f"{key}.penetration_mm", positive=True)
    rpm = as_float(spec.get("rpm", 5.0), f"{key}.rpm", positive=True)
    seed = as_int(spec.get("seed", 0), f"{key}.seed", minimum=0)
    body = as_str(spec.get("body", "cutterhead"), f"{key}.body")
    comps = spec.get("components", list(COMPONENTS))
    if not isinstance(comps, list) or any(c not in COMPONENTS for c in comps):
        raise ConfigError(
            f"expected a list of {', '.join(COMPONENTS)}, found {comps!r}", key=f"{key}.components"
        )
    motor_dofs = _motor_dofs(spec, key)
    scale = as_float(spec.get("load_scale", 1.0), f"{key}.load_scale", nonnegative=True)
    include_mean = spec.get("include_mean", True)
    if not isinstance(include_mean, bool):
        raise ConfigError(
            f"expected true or false, found {include_mean!r}", key=f"{key}.include_mean"
        )
    ramp_s = as_float(spec.get("ramp_s", 1.0), f"{key}.ramp_s", nonnegative=True)
    band = _band(spec.get("band_hz", [0.2, 80.0]), f"{key}.band_hz")
    if band[1] > MAX_BAND_HZ:
        raise ConfigError(
            f"the generator synthesises up to {MAX_BAND_HZ:g} Hz, found {band[1]:g}",
            key=f"{key}.band_hz",
        )
    omega = 2.0 * math.pi * rpm / 60.0
    rng = np.random.default_rng(seed)
    tau = t - t[0]
    # the generator's own time base (see own_grid): the same series whatever the model step;
    # only content above the model grid's Nyquist frequency, which it cannot carry, is left out
    tau_g = own_grid(float(tau[-1]), band[1])
    dt_g = float(tau_g[1] - tau_g[0])
    band_g = (band[0], min(band[1], 0.5 / dt))
    inside = tau_g <= tau[-1] * (1.0 + 1e-12)  # the overhang to the whole second is not used
    steady = inside & (tau_g >= ramp_s) if tau[-1] > ramp_s else inside

    if mode == "cutters":
        loads = _cutter_loads(spec, tau_g, dt_g, p_mm, omega, band_g, rng, key)
    else:
        loads = _statistical_loads(spec, tau_g, dt_g, p_mm, omega, band_g, rng, steady, key)
    if not include_mean:
        loads = {c: v - v[steady].mean() for c, v in loads.items()}
    ramp = _ramp(tau_g, ramp_s)
    loads = {c: v * ramp for c, v in loads.items()}

    own = {f"{body}.{c}": scale * loads[c] for c in comps}
    if motor_dofs:
        torques = _motor_torques(
            spec, loads["rz"], ramp, steady, dt_g, band_g, motor_dofs, rng, key, include_mean
        )
        own.update({d: scale * torques[d] for d in motor_dofs})
    stop = int(np.searchsorted(tau_g, tau[-1] * (1.0 - 1e-12))) + 1
    return t[0] + tau_g[:stop], {d: v[:stop] for d, v in own.items()}


def own_grid(span_s: float, band_hi_hz: float) -> np.ndarray:
    """The generator's own time grid (s, from 0) for a simulation of ``span_s`` seconds.

    Its rate is the smallest power of two at or above OWN_RATE_FACTOR (16) × the band's upper
    edge (2048 Hz for the default 80 Hz band), so a component at the band edge loses at most
    about 1 % of its power to the linear interpolation onto the model grid; it spans the
    simulation rounded up to whole seconds, so steps that do not divide the duration exactly
    still draw the same realisation.
    """
    fs = 2.0 ** math.ceil(math.log2(OWN_RATE_FACTOR * band_hi_hz))
    span = max(1.0, math.ceil(span_s - 1e-9))
    return np.arange(int(round(span * fs)) + 1) / fs


# -- helpers ------------------------------------------------------------------------------


def _motor_dofs(spec: Mapping[str, Any], key: str) -> list[str]:
    if "motor_dofs" in spec:
        if "motors" in spec:
            raise ConfigError("give motors (a count) or motor_dofs (names), not both", key=key)
        dofs = spec["motor_dofs"]
        if not isinstance(dofs, list) or any(not isinstance(d, str) or "." not in d for d in dofs):
            raise ConfigError(
                f"expected a list of 'body.rz' names, found {dofs!r}", key=f"{key}.motor_dofs"
            )
        return list(dofs)
    n = spec.get("motors", 8)
    if isinstance(n, bool) or not isinstance(n, int) or n < 0:
        raise ConfigError(f"expected a motor count >= 0, found {n!r}", key=f"{key}.motors")
    return [f"motor_{i}.rz" for i in range(1, n + 1)]


def _band(value: Any, key: str) -> tuple[float, float]:
    if not isinstance(value, list | tuple) or len(value) != 2:
        raise ConfigError(f"expected [low_hz, high_hz], found {value!r}", key=key)
    lo = as_float(value[0], f"{key}[0]", nonnegative=True)
    hi = as_float(value[1], f"{key}[1]", positive=True)
    if hi <= lo:
        raise ConfigError(f"need low < high, found {value!r}", key=key)
    return lo, hi


def _ramp(tau: np.ndarray, ramp_s: float) -> np.ndarray:
    """Raised-cosine start 0 → 1 over ramp_s (s), so the mean load does not hit as a step."""
    if ramp_s <= 0:
        return np.ones_like(tau)
    x = np.clip(tau / ramp_s, 0.0, 1.0)
    return 0.5 - 0.5 * np.cos(np.pi * x)


def band_noise(
    rng: np.random.Generator, n: int, dt: float, band: tuple[float, float], size: int = 1
) -> np.ndarray:
    """(size, n) Gaussian noise, flat spectrum in ``band`` (Hz), each row zero mean, unit RMS."""
    white = rng.standard_normal((size, n))
    spec = np.fft.rfft(white, axis=1)
    f = np.fft.rfftfreq(n, dt)
    hi = min(band[1], 0.5 / dt)
    spec[:, (f < band[0]) | (f > hi)] = 0.0
    x = np.fft.irfft(spec, n=n, axis=1)
    x -= x.mean(axis=1, keepdims=True)
    std = x.std(axis=1, keepdims=True)
    return x / np.where(std > 0, std, 1.0)


def _sub(spec: Mapping[str, Any], name: str, allowed: tuple, key: str) -> Mapping[str, Any]:
    d = spec.get(name) or {}
    check_keys(d, f"{key}.{name}", allowed)
    return d


def _layout(spec: Mapping[str, Any], key: str, spacing: float | None) -> tuple:
    lay = _sub(spec, "layout", LAYOUT_KEYS, key)
    k = f"{key}.layout"
    if "radii_m" in lay or "angles_deg" in lay:
        radii, angles = lay.get("radii_m"), lay.get("angles_deg")
        if not isinstance(radii, list) or not isinstance(angles, list) or not radii:
            raise ConfigError("give both radii_m and angles_deg as lists", key=k)
        if len(radii) != len(angles):
            raise ConfigError(f"radii_m has {len(radii)} entries, angles_deg {len(angles)}", key=k)
        r = np.array(
            [as_float(x, f"{k}.radii_m[{i}]", nonnegative=True) for i, x in enumerate(radii)]
        )
        a = np.radians([as_float(x, f"{k}.angles_deg[{i}]") for i, x in enumerate(angles)])
        s = spacing if spacing is not None else float(np.median(np.diff(np.sort(r))))
        return r, a, max(s, 1e-3)
    n = as_int(lay.get("count", DEFAULT_LAYOUT["count"]), f"{k}.count", minimum=1)
    big_r = as_float(
        lay.get("face_radius_m", DEFAULT_LAYOUT["face_radius_m"]),
        f"{k}.face_radius_m",
        positive=True,
    )
    arms = as_int(lay.get("arms", DEFAULT_LAYOUT["arms"]), f"{k}.arms", minimum=1)
    twist = as_float(lay.get("twist_deg", DEFAULT_LAYOUT["twist_deg"]), f"{k}.twist_deg")
    s = big_r / n if spacing is None else spacing
    r = (np.arange(n) + 0.5) * s
    if r[-1] > big_r + 1e-9:
        raise ConfigError(f"{n} cutters at {s} m spacing do not fit in radius {big_r} m", key=k)
    # multi-arm spiral: consecutive cutters on consecutive arms, each arm twisted with radius
    a = 2.0 * np.pi * (np.arange(n) % arms) / arms + np.radians(twist) * r / big_r
    return r, a, s


def _cutter_loads(spec, tau, dt, p_mm, omega, band, rng, key) -> dict[str, np.ndarray]:
    rock = _sub(spec, "rock", ROCK_KEYS, key)
    ucs = (
        as_float(rock.get("ucs_mpa", DEFAULT_ROCK["ucs_mpa"]), f"{key}.rock.ucs_mpa", positive=True)
        * 1e6
    )
    sig_t = (
        as_float(
            rock.get("tensile_mpa", DEFAULT_ROCK["tensile_mpa"]),
            f"{key}.rock.tensile_mpa",
            positive=True,
        )
        * 1e6
    )
    cut = _sub(spec, "cutter", CUTTER_GEOM_KEYS, key)
    ck = f"{key}.cutter"
    radius = as_float(
        cut.get("radius_m", DEFAULT_CUTTER["radius_m"]), f"{ck}.radius_m", positive=True
    )
    tip = as_float(
        cut.get("tip_width_m", DEFAULT_CUTTER["tip_width_m"]), f"{ck}.tip_width_m", positive=True
    )
    c = as_float(cut.get("c", DEFAULT_CUTTER["c"]), f"{ck}.c", positive=True)
    psi = as_float(cut.get("psi", DEFAULT_CUTTER["psi"]), f"{ck}.psi")
    if not -0.2 <= psi <= 0.2:
        raise ConfigError(f"psi must be in [-0.2, 0.2], found {psi}", key=f"{ck}.psi")
    spacing = None
    if "spacing_m" in cut:
        spacing = as_float(cut["spacing_m"], f"{ck}.spacing_m", positive=True)
    p = p_mm / 1000.0
    if p >= radius:
        raise ConfigError(
            f"penetration {p_mm} mm/rev must be below the cutter radius",
            key=f"{key}.penetration_mm",
        )
    r, a0, s = _layout(spec, key, spacing)
    n_cut = r.size
    _, fn_hard, fr_hard = csm_forces(ucs, sig_t, p, radius, tip, s, c, psi)

    fluct = as_float(spec.get("fluctuation", 0.35), f"{key}.fluctuation", nonnegative=True)
    imp = _sub(spec, "impacts", IMPACT_KEYS, key)
    rate = as_float(imp.get("rate_hz", 0.2), f"{key}.impacts.rate_hz", nonnegative=True)
    factor = as_float(imp.get("factor", 2.0), f"{key}.impacts.factor", nonnegative=True)
    dur = as_float(imp.get("duration_s", 0.02), f"{key}.impacts.duration_s", positive=True)
    d_face = as_float(spec.get("face_offset_m", 0.8), f"{key}.face_offset_m")

    # composite face: soft rock beyond a straight interface at distance d from the centre
    comp = spec.get("composite")
    soft = None
    if comp is not None:
        soft = _composite(comp, r.max(), key, ucs, sig_t, p, radius, tip, s, c, psi)

    n = tau.size
    # impacts: Poisson arrivals, each on a random cutter, half-sine pulse of `dur`
    n_imp = int(rng.poisson(rate * (tau[-1] - tau[0]))) if rate > 0 else 0
    t_imp = np.sort(rng.uniform(tau[0], tau[-1], n_imp))
    who = rng.integers(0, n_cut, n_imp)
    amp = factor * rng.uniform(0.5, 1.5, n_imp)

    out = {comp_: np.zeros(n) for comp_ in COMPONENTS}
    chunk = max(1, int(1e6 // max(n, 1)))  # cutters per block: about 8 MB per array
    for start in range(0, n_cut, chunk):
        idx = np.arange(start, min(n_cut, start + chunk))
        mult = 1.0 + fluct * band_noise(rng, n, dt, band, idx.size)
        for j, i in enumerate(idx):
            for ti, ai in zip(t_imp[who == i], amp[who == i], strict=True):
                w = (tau >= ti) & (tau <= ti + dur)
                mult[j, w] += ai * np.sin(np.pi * (tau[w] - ti) / dur)
        mult = np.maximum(mult, 0.0)  # the rock never pulls the cutter
        theta = a0[idx, None] + omega * tau[None, :]
        px, py = r[idx, None] * np.cos(theta), r[idx, None] * np.sin(theta)
        fn = np.full((idx.size, n), fn_hard)
        fr = np.full((idx.size, n), fr_hard)
        if soft is not None:
            ex, ey, dist, coef, fn_soft, fr_soft = soft
            in_soft = px * ex + py * ey > dist
            fn = np.where(in_soft, fn_soft, coef * fn_hard)
            fr = np.where(in_soft, fr_soft, coef * fr_hard)
        fn, fr = fn * mult, fr * mult
        # force on the head: Fz = −Fn; rolling force opposes the cutter velocity (−t̂ Fr)
        fx = fr * np.sin(theta)
        fy = -fr * np.cos(theta)
        fz = -fn
        out["x"] += fx.sum(0)
        out["y"] += fy.sum(0)
        out["z"] += fz.sum(0)
        out["rx"] += (py * fz - d_face * fy).sum(0)
        out["ry"] += (d_face * fx - px * fz).sum(0)
        out["rz"] += (px * fy - py * fx).sum(0)
    return out


def _composite(comp, face_r, key, ucs, sig_t, p, radius, tip, s, c, psi) -> tuple:
    k = f"{key}.composite"
    check_keys(comp, k, COMPOSITE_KEYS)
    if ("interface_m" in comp) == ("soft_share" in comp):
        raise ConfigError("give exactly one of interface_m or soft_share", key=k)
    if "interface_m" in comp:
        dist = as_float(comp["interface_m"], f"{k}.interface_m")
        if abs(dist) >= face_r:
            raise ConfigError(
                f"the interface must cross the face (|d| < {face_r:.3f} m), found {dist}",
                key=f"{k}.interface_m",
            )
    else:
        share = as_float(comp["soft_share"], f"{k}.soft_share")
        if not 0.0 < share < 1.0:
            raise ConfigError(f"must be in (0, 1), found {share}", key=f"{k}.soft_share")
        dist = face_r * _interface_for_share(share)
    direction = math.radians(as_float(comp.get("direction_deg", 90.0), f"{k}.direction_deg"))
    soft_ucs = as_float(comp.get("soft_ucs_mpa", 60.0), f"{k}.soft_ucs_mpa", positive=True)
    soft_t = as_float(
        comp.get("soft_tensile_mpa", soft_ucs / 12.5), f"{k}.soft_tensile_mpa", positive=True
    )
    coef = as_float(comp.get("hard_coefficient", 1.2438), f"{k}.hard_coefficient", positive=True)
    _, fn_soft, fr_soft = csm_forces(soft_ucs * 1e6, soft_t * 1e6, p, radius, tip, s, c, psi)
    return math.cos(direction), math.sin(direction), dist, coef, fn_soft, fr_soft


def _interface_for_share(share: float) -> float:
    """d/R of a straight cut leaving the area fraction ``share`` beyond it (bisection)."""

    def segment(x: float) -> float:
        th = 2.0 * math.acos(x)
        return (th - math.sin(th)) / (2.0 * math.pi)

    lo, hi = -1.0, 1.0
    for _ in range(80):
        mid = 0.5 * (lo + hi)
        if segment(mid) > share:
            lo = mid
        else:
            hi = mid
    return 0.5 * (lo + hi)


def _statistical_loads(spec, tau, dt, p_mm, omega, band, rng, steady, key) -> dict:
    rms_in = _sub(spec, "rms", tuple(RMS_KEYS), key)
    given = {name: as_float(v, f"{key}.rms.{name}", nonnegative=True) for name, v in rms_in.items()}
    law = spec.get("torque_law", False)
    if law is not False:
        if law is True:
            a, b = TORQUE_LAW
        else:
            check_keys(law, f"{key}.torque_law", ("a_knm", "b_knm"))
            a = as_float(law.get("a_knm", TORQUE_LAW[0]), f"{key}.torque_law.a_knm")
            b = as_float(law.get("b_knm", TORQUE_LAW[1]), f"{key}.torque_law.b_knm")
        if "torque_knm" in given:
            raise ConfigError(
                "give rms.torque_knm or torque_law, not both", key=f"{key}.torque_law"
            )
    missing = [k for k in RMS_KEYS if k not in given and not (k == "torque_knm" and law)]
    if missing and not 3.0 <= p_mm <= 7.0:
        raise ConfigError(
            f"[A] table 4 covers 3-7 mm/rev, found {p_mm}; give rms values for "
            + ", ".join(missing),
            key=f"{key}.penetration_mm",
        )
    table = table4_rms(p_mm)
    fl = _sub(spec, "fluctuation", ("torque", "axial"), key)
    f_t = as_float(fl.get("torque", 0.03), f"{key}.fluctuation.torque", nonnegative=True)
    f_a = as_float(fl.get("axial", 0.09), f"{key}.fluctuation.axial", nonnegative=True)
    share = as_float(spec.get("periodic_share", 0.3), f"{key}.periodic_share", nonnegative=True)
    if share > 1:
        raise ConfigError(f"must be in [0, 1], found {share}", key=f"{key}.periodic_share")

    n = tau.size
    noise = band_noise(rng, n, dt, band, 6)
    # one phase per rotating imbalance: torque, axial, in-plane force pair, moment pair
    phases = rng.uniform(0.0, 2.0 * np.pi, 4)
    pair = {"rz": 0, "z": 1, "x": 2, "y": 2, "rx": 3, "ry": 3}

    def fluctuation(i: int, rms: float, axis_phase: float) -> np.ndarray:
        """Zero-mean series of RMS ``rms`` over the steady part: periodic share + broadband."""
        periodic = np.cos(omega * tau + phases[pair[comp]] + axis_phase)
        x = math.sqrt(share) * periodic * math.sqrt(2.0) + math.sqrt(1.0 - share) * noise[i]
        x = x - x[steady].mean()
        r = math.sqrt(float(np.mean(x[steady] ** 2)))
        return x * (rms / r) if r > 0 else x

    out = {}
    for i, (name, (comp, unit)) in enumerate(RMS_KEYS.items()):
        if name == "torque_knm" and law:
            mean = (a * p_mm + b) * unit
            out[comp] = -(mean + fluctuation(i, f_t * mean, 0.0))
        elif name in ("torque_knm", "axial_kn"):
            f = f_t if name == "torque_knm" else f_a
            rms = given.get(name, table[name]) * unit
            mean = rms / math.sqrt(1.0 + f * f)  # RMS of table 4 includes the mean
            out[comp] = -(mean + fluctuation(i, f * mean, 0.0))
        else:
            rms = given.get(name, table[name]) * unit
            # x and y (rx and ry) parts of a rotating imbalance are 90° apart
            out[comp] = fluctuation(i, rms, 0.0 if comp in ("x", "rx") else -np.pi / 2)
    return out


def _motor_torques(
    spec, load_rz, ramp, steady, dt, band, motor_dofs, rng, key, include_mean
) -> dict[str, np.ndarray]:
    """Motor torques (N·m, +rz) balancing the load torque through the gear train."""
    g = gear_ratio(spec, key)
    how = as_str(spec.get("motor_balance", "mean"), f"{key}.motor_balance")
    if how not in ("mean", "instantaneous"):
        raise ConfigError(
            f"unknown motor_balance '{how}'; valid: mean, instantaneous", key=f"{key}.motor_balance"
        )
    ripple = as_float(spec.get("motor_ripple", 0.01), f"{key}.motor_ripple", nonnegative=True)
    nm = len(motor_dofs)
    if how == "mean":
        unramped = np.divide(load_rz, ramp, out=np.zeros_like(load_rz), where=ramp > 0)
        mean_load = float(unramped[steady].mean())
        base = -mean_load * ramp / (nm * g)
    else:
        base = -load_rz / (nm * g)
    level = abs(float(base[steady].mean())) if include_mean else abs(float(base.std()))
    noise = band_noise(rng, load_rz.size, dt, band, nm)
    return {d: base + ripple * level * noise[i] * ramp for i, d in enumerate(motor_dofs)}


# -- actuator impacts ---------------------------------------------------------------------

#: the ``actuator_impacts`` generator's keys
IMPACT_GENERATOR_KEYS = (
    "body",
    "seed",
    "rate_hz",
    "duration_s",
    "spread",
    "axial_kn",
    "horizontal_kn",
    "load_scale",
)
#: actuator direction → (its peak-force key, the DOF component it loads, the force's sign)
ACTUATORS = {"axial": ("axial_kn", "z", -1.0), "horizontal": ("horizontal_kn", "x", 1.0)}


def impact_levels(spec: Mapping[str, Any]) -> dict[str, str]:
    """The calibratable levels of an ``actuator_impacts`` entry: name → the entry's key that
    holds it. ``impact_axial_kn`` (key ``axial_kn``) and ``impact_horizontal_kn`` (key
    ``horizontal_kn``) are the peak forces (kN) of the axial and horizontal actuators; only
    the actuators the entry gives are there."""
    if not isinstance(spec, Mapping):
        return {}
    return {f"impact_{name}_kn": k for name, (k, _, _) in ACTUATORS.items() if k in spec}


def impact_dof_levels(spec: Mapping[str, Any]) -> dict[str, tuple[str, float]]:
    """The DOF each actuator of a (validated) ``actuator_impacts`` entry loads → (its level's
    name, the entry's value in kN)."""
    body = spec.get("body", "cutterhead")
    return {
        f"{body}.{comp}": (f"impact_{name}_kn", float(spec[k]))
        for name, (k, comp, _) in ACTUATORS.items()
        if k in spec
    }


def generate_impacts(
    spec: Mapping[str, Any], t: np.ndarray, *, key: str = "excitation[0]"
) -> dict[str, np.ndarray]:
    """Impact loads of hydraulic actuators at the cutterhead (a test bed's excitation), on the
    uniform time grid ``t`` (s): DOF name → force (N).

    Each actuator (``axial_kn``: along −z, pushing the head back as the rock does;
    ``horizontal_kn``: along +x) strikes at Poisson arrival times of mean rate ``rate_hz``
    (default 2 per second), each impact a half-sine pulse of ``duration_s`` (default 0.02 s) whose
    peak is the actuator's level (kN) times a factor drawn uniformly in [1 − spread, 1 + spread]
    (``spread`` default 0.5). The actuators draw independent streams from ``seed``; arrivals and
    peaks are drawn in continuous time over the simulation rounded up to whole seconds and the
    pulses are evaluated at the grid's times, so the load is the same at any step that resolves
    a pulse (``duration_s`` ≥ 2 steps, else a ConfigError).
    """
    if not isinstance(spec, Mapping):
        raise ConfigError(f"expected a mapping, found {spec!r}", key=key)
    check_keys(spec, key, IMPACT_GENERATOR_KEYS)
    given = [d for d, (k, _, _) in ACTUATORS.items() if k in spec]
    if not given:
        raise ConfigError("give axial_kn, horizontal_kn or both (peak force, kN)", key=key)
    t = np.asarray(t, dtype=float)
    if t.ndim != 1 or t.size < 4:
        raise ValueError(f"the time grid needs at least 4 samples, found shape {t.shape}")
    dt = float(t[1] - t[0])
    seed = as_int(spec.get("seed", 0), f"{key}.seed", minimum=0)
    body = as_str(spec.get("body", "cutterhead"), f"{key}.body")
    rate = as_float(spec.get("rate_hz", 2.0), f"{key}.rate_hz", positive=True)
    dur = as_float(spec.get("duration_s", 0.02), f"{key}.duration_s", positive=True)
    spread = as_float(spec.get("spread", 0.5), f"{key}.spread", nonnegative=True)
    if spread > 1:
        raise ConfigError(f"must be in [0, 1], found {spread}", key=f"{key}.spread")
    if dur < 2.0 * dt * (1 - 1e-9):
        raise ConfigError(
            f"a {dur:g} s pulse is not resolved by the model step dt = {dt:g} s: give "
            f"duration_s >= {2 * dt:g} s (two steps) or a smaller model.dt",
            key=f"{key}.duration_s",
        )
    scale = as_float(spec.get("load_scale", 1.0), f"{key}.load_scale", nonnegative=True)
    tau = t - t[0]
    span = max(1.0, math.ceil(float(tau[-1]) - 1e-9))
    out = {}
    for i, (name, (k, comp, sign)) in enumerate(ACTUATORS.items()):
        if name not in given:
            continue
        level = as_float(spec[k], f"{key}.{k}", positive=True) * 1e3
        rng = np.random.default_rng([seed, i])
        n_imp = int(rng.poisson(rate * span))
        starts = np.sort(rng.uniform(0.0, span, n_imp))
        peaks = level * rng.uniform(1.0 - spread, 1.0 + spread, n_imp)
        f = np.zeros(t.size)
        lo = np.searchsorted(tau, starts, side="left")
        hi = np.searchsorted(tau, starts + dur, side="right")
        for t0, a, j0, j1 in zip(starts, peaks, lo, hi, strict=True):
            f[j0:j1] += a * np.sin(np.pi * (tau[j0:j1] - t0) / dur)
        out[f"{body}.{comp}"] = sign * scale * f
    return out


__all__ = [
    "ACTUATORS",
    "COMPONENTS",
    "RMS_KEYS",
    "TABLE4",
    "csm_forces",
    "generate_impacts",
    "generate_loads",
    "impact_dof_levels",
    "impact_levels",
    "table4_rms",
]
