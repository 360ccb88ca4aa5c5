"""Measured forces from a log drive a model: the simulated sensors equal an independent
solution (scipy.signal.lsim on the continuous state-space model, exact for forces linear
between samples) of the same chain."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
from scipy import signal

from tbmcal.app.commands import simulate
from tbmcal.config.schema import config_from_dict

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "measurements"))
from make_synthetic import TRUTH, chain_response  # noqa: E402  (the generator of the example log)

FS, DURATION = 200.0, 6.0


def _log(tmp_path):
    rng = np.random.default_rng(7)
    t = np.arange(int(DURATION * FS) + 1) / FS
    sos = signal.butter(4, [0.5, 30.0], "bandpass", fs=FS, output="sos")
    f2, f4 = (300.0 * signal.sosfiltfilt(sos, rng.standard_normal(t.size)) for _ in range(2))
    tf = np.arange((t.size - 1) * 20 + 1) / (FS * 20)  # lsim on a 4 kHz grid, forces linear
    acc = chain_response(TRUTH["masses_kg"], TRUTH["k_N_per_m"], TRUTH["modal_zeta"], tf,
                         {1: np.interp(tf, t, f2), 3: np.interp(tf, t, f4)})  # fmt: skip
    path = tmp_path / "log.csv"
    np.savetxt(path, np.column_stack([t, f2, f4]), delimiter=",", header="t,F2,F4", comments="")
    return path, tf, acc


def _error(tmp_path, path, tf, acc, dt, integrator="exact"):
    m, k = TRUTH["masses_kg"], TRUTH["k_N_per_m"]
    bodies = [{"name": f"m{i + 1}", "mass": m[i], "dofs": ["x"]} for i in range(4)]
    springs = [{"name": "k1", "between": ["m1.x", "ground"], "k": k[0]}] + [
        {"name": f"k{i + 1}", "between": [f"m{i}.x", f"m{i + 1}.x"], "k": k[i]} for i in (1, 2, 3)
    ]
    cfg = config_from_dict(
        {
            "name": "log-driven",
            "model": {
                "bodies": bodies,
                "springs": springs,
                "damping": {"modal_zeta": TRUTH["modal_zeta"]},
                "dt": dt,
                "integrator": integrator,
            },  # fmt: skip
            "excitation": [{"dof": "m2.x", "channel": "F2"}, {"dof": "m4.x", "channel": "F4"}],
            "measurement": {"file": str(path), "time_column": "t"},
            "sensors": [{"name": f"a{i + 1}", "dof": f"m{i + 1}.x"} for i in range(4)],
        },
        base_dir=tmp_path,
    )
    res = simulate(cfg, out=tmp_path / f"run{dt}{integrator}").result
    ref = np.array([np.interp(res.time, tf, a) for a in acc])
    return np.sqrt(np.mean((res.outputs - ref) ** 2, axis=1) / np.mean(ref**2, axis=1)).max()


def test_log_forces_drive_the_chain_like_lsim(tmp_path):
    path, tf, acc = _log(tmp_path)
    # the exact integrator takes the logged forces as linear between samples, as lsim does:
    # equal to rounding at any step
    for dt in (5e-3, 1e-3, 2.5e-4):
        assert _error(tmp_path, path, tf, acc, dt) < 1e-9, dt
    coarse, fine = (_error(tmp_path, path, tf, acc, dt, "newmark") for dt in (1e-3, 2.5e-4))
    # Newmark's period error (58 Hz top mode: ω·dt = 0.36 at 1 ms), falling as dt²: measured
    # 5.5 % and 0.34 % NRMSE, ratio 16
    assert fine < 5e-3
    assert 12 < coarse / fine < 20
