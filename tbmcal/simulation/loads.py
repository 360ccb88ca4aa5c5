"""Synthesised cutterhead loads: the ``cutterhead_loads`` excitation generator.

``generate_loads(spec, t)`` maps DOF names (``cutterhead.x`` … ``cutterhead.rz``,
``motor_1.rz`` …) to force (N) and moment (N·m) series on the uniform time grid ``t`` (s),
deterministic for a given ``seed``; ``spec`` is the config entry read once by
:func:`~tbmcal.simulation.load_specs.cutterhead_spec`. Two modes (docs/templates.md,
"Cutterhead loads"):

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

from ..exceptions import ConfigError
from .load_specs import (
    COMPONENTS,
    ActuatorImpacts,
    Composite,
    CutterheadLoads,
    CutterLoads,
    Layout,
    StatisticalLoads,
)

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
#: the generator's own grid runs at (a power of two at or above) this many times the band's
#: upper edge, independent of the model step (own_grid)
OWN_RATE_FACTOR = 16.0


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


def generate_loads(
    spec: CutterheadLoads, t: np.ndarray, *, key: str = "excitation[0]"
) -> dict[str, np.ndarray]:
    """Cutterhead (and motor) loads on the time grid ``t`` (s): DOF name → series (N, N·m),
    the linear interpolant of :func:`generate_loads_own` at ``t``.

    ``spec``: a read entry (:func:`~tbmcal.simulation.load_specs.cutterhead_spec`; keys in
    docs/templates.md, "Cutterhead loads"). Raises ConfigError naming ``<key>.<field>`` for a
    composite interface that misses the face or cutters that do not fit on it.
    """
    times, own = generate_loads_own(spec, t, key=key)
    return {d: np.interp(t, times, v) for d, v in own.items()}


def generate_loads_own(
    spec: CutterheadLoads, t: np.ndarray, *, key: str = "excitation[0]"
) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    """The loads of :func:`generate_loads` on the generator's own grid (:func:`own_grid`,
    from t[0] to the first sample at or after t[-1]): (times (s), DOF name → series). The
    exact integrator takes them at this resolution (a 5 ms model grid would drop the 60-80 Hz
    content of the default band)."""
    if not isinstance(spec, CutterLoads | StatisticalLoads):
        raise TypeError(f"expected a cutterhead_loads spec (cutterhead_spec), found {spec!r}")
    t = np.asarray(t, dtype=float)
    if t.ndim != 1 or t.size < 4:
        raise ValueError(f"the time grid needs at least 4 samples, found shape {t.shape}")
    dt = float(t[1] - t[0])
    if dt <= 0 or not np.allclose(np.diff(t), dt, rtol=1e-6, atol=1e-12):
        raise ValueError("the time grid must be uniform and increasing")

    band, ramp_s = spec.band_hz, spec.ramp_s
    omega = 2.0 * math.pi * spec.rpm / 60.0
    rng = np.random.default_rng(spec.seed)
    tau = t - t[0]
    # the generator's own time base (see own_grid): the same series whatever the model step;
    # only content above the model grid's Nyquist frequency, which it cannot carry, is left out
    tau_g = own_grid(float(tau[-1]), band[1])
    dt_g = float(tau_g[1] - tau_g[0])
    band_g = (band[0], min(band[1], 0.5 / dt))
    inside = tau_g <= tau[-1] * (1.0 + 1e-12)  # the overhang to the whole second is not used
    steady = inside & (tau_g >= ramp_s) if tau[-1] > ramp_s else inside

    if isinstance(spec, CutterLoads):
        loads = _cutter_loads(spec, tau_g, dt_g, omega, band_g, rng, key)
    else:
        loads = _statistical_loads(spec, tau_g, dt_g, omega, band_g, rng, steady)
    if not spec.include_mean:
        loads = {c: v - v[steady].mean() for c, v in loads.items()}
    ramp = _ramp(tau_g, ramp_s)
    loads = {c: v * ramp for c, v in loads.items()}

    scale = spec.load_scale
    own = {f"{spec.body}.{c}": scale * loads[c] for c in spec.components}
    motor_dofs = spec.motor_dof_names
    if motor_dofs:
        torques = _motor_torques(spec, loads["rz"], ramp, steady, dt_g, band_g, motor_dofs, rng)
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


def _layout(lay: Layout, key: str, spacing: float | None) -> tuple:
    """(radii (m), angles (rad), spacing (m)) of the cutters."""
    if lay.radii_m is not None and lay.angles_deg is not None:
        r = np.array(lay.radii_m)
        a = np.radians(lay.angles_deg)
        s = spacing if spacing is not None else float(np.median(np.diff(np.sort(r))))
        return r, a, max(s, 1e-3)
    n, big_r, arms = lay.count, lay.face_radius_m, lay.arms
    s = big_r / n if spacing is None else spacing
    r = (np.arange(n) + 0.5) * s
    if r[-1] > big_r + 1e-9:
        raise ConfigError(
            f"{n} cutters at {s} m spacing do not fit in radius {big_r} m", key=f"{key}.layout"
        )
    # multi-arm spiral: consecutive cutters on consecutive arms, each arm twisted with radius
    a = 2.0 * np.pi * (np.arange(n) % arms) / arms + np.radians(lay.twist_deg) * r / big_r
    return r, a, s


def _cutter_loads(spec: CutterLoads, tau, dt, omega, band, rng, key) -> dict[str, np.ndarray]:
    ucs = spec.rock.ucs_mpa * 1e6
    sig_t = spec.rock.tensile_mpa * 1e6
    cut = spec.cutter
    radius, tip, c, psi = cut.radius_m, cut.tip_width_m, cut.c, cut.psi
    p = spec.penetration_mm / 1000.0
    r, a0, s = _layout(spec.layout, key, cut.spacing_m)
    n_cut = r.size
    _, fn_hard, fr_hard = csm_forces(ucs, sig_t, p, radius, tip, s, c, psi)

    fluct = spec.fluctuation
    rate, factor, dur = spec.impacts.rate_hz, spec.impacts.factor, spec.impacts.duration_s
    d_face = spec.face_offset_m

    # composite face: soft rock beyond a straight interface at distance d from the centre
    soft = None
    if spec.composite is not None:
        soft = _composite(spec.composite, r.max(), key, p, radius, tip, s, c, psi)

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


def _composite(comp: Composite, face_r, key, p, radius, tip, s, c, psi) -> tuple:
    if comp.interface_m is not None:
        dist = comp.interface_m
        if abs(dist) >= face_r:
            raise ConfigError(
                f"the interface must cross the face (|d| < {face_r:.3f} m), found {dist}",
                key=f"{key}.composite.interface_m",
            )
    else:
        dist = face_r * _interface_for_share(comp.soft_share)
    direction = math.radians(comp.direction_deg)
    soft_ucs, soft_t = comp.soft_ucs_mpa, comp.soft_tensile
    _, fn_soft, fr_soft = csm_forces(soft_ucs * 1e6, soft_t * 1e6, p, radius, tip, s, c, psi)
    return math.cos(direction), math.sin(direction), dist, comp.hard_coefficient, fn_soft, fr_soft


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


def _statistical_loads(spec: StatisticalLoads, tau, dt, omega, band, rng, steady) -> dict:
    p_mm, law = spec.penetration_mm, spec.torque_law
    if law is not None:
        a, b = law.a_knm, law.b_knm
    table = table4_rms(p_mm)
    f_t, f_a = spec.fluctuation.torque, spec.fluctuation.axial
    share = spec.periodic_share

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
        given = getattr(spec.rms, name)
        rms = (table[name] if given is None else given) * unit
        if name == "torque_knm" and law is not None:
            mean = (a * p_mm + b) * unit
            out[comp] = -(mean + fluctuation(i, f_t * mean, 0.0))
        elif name in ("torque_knm", "axial_kn"):
            f = f_t if name == "torque_knm" else f_a
            mean = rms / math.sqrt(1.0 + f * f)  # RMS of table 4 includes the mean
            out[comp] = -(mean + fluctuation(i, f * mean, 0.0))
        else:
            # x and y (rx and ry) parts of a rotating imbalance are 90° apart
            out[comp] = fluctuation(i, rms, 0.0 if comp in ("x", "rx") else -np.pi / 2)
    return out


def _motor_torques(
    spec: CutterheadLoads, load_rz, ramp, steady, dt, band, motor_dofs, rng
) -> dict[str, np.ndarray]:
    """Motor torques (N·m, +rz) balancing the load torque through the gear train."""
    g = spec.gear_ratio
    how, ripple, include_mean = spec.motor_balance, spec.motor_ripple, spec.include_mean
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


def impact_dof_levels(spec: ActuatorImpacts) -> dict[str, tuple[str, float]]:
    """The DOF each actuator of an ``actuator_impacts`` spec loads → (its level's name, the
    spec's value in kN)."""
    return {
        f"{spec.body}.{comp}": (f"impact_{name}_kn", getattr(spec, k))
        for name, (k, comp, _) in ACTUATORS.items()
        if getattr(spec, k) is not None
    }


def generate_impacts(
    spec: ActuatorImpacts, t: np.ndarray, *, key: str = "excitation[0]"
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
    if not isinstance(spec, ActuatorImpacts):
        raise TypeError(f"expected an actuator_impacts spec (impacts_spec), found {spec!r}")
    t = np.asarray(t, dtype=float)
    if t.ndim != 1 or t.size < 4:
        raise ValueError(f"the time grid needs at least 4 samples, found shape {t.shape}")
    dt = float(t[1] - t[0])
    dur, spread = spec.duration_s, spec.spread
    if dur < 2.0 * dt * (1 - 1e-9):
        raise ConfigError(
            f"a {dur:g} s pulse is not resolved by the model step dt = {dt:g} s: give "
            f"duration_s >= {2 * dt:g} s (two steps) or a smaller model.dt",
            key=f"{key}.duration_s",
        )
    tau = t - t[0]
    span = max(1.0, math.ceil(float(tau[-1]) - 1e-9))
    out = {}
    for i, (k, comp, sign) in enumerate(ACTUATORS.values()):
        if getattr(spec, k) is None:
            continue
        level = getattr(spec, k) * 1e3
        rng = np.random.default_rng([spec.seed, i])
        n_imp = int(rng.poisson(spec.rate_hz * span))
        starts = np.sort(rng.uniform(0.0, span, n_imp))
        peaks = level * rng.uniform(1.0 - spread, 1.0 + spread, n_imp)
        f = np.zeros(t.size)
        lo = np.searchsorted(tau, starts, side="left")
        hi = np.searchsorted(tau, starts + dur, side="right")
        for t0, a, j0, j1 in zip(starts, peaks, lo, hi, strict=True):
            f[j0:j1] += a * np.sin(np.pi * (tau[j0:j1] - t0) / dur)
        out[f"{spec.body}.{comp}"] = sign * spec.load_scale * f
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
