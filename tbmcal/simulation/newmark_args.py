"""Kernel inputs of the Newmark integrator, :mod:`tbmcal.kernels.newmark`: mass-normalised
modal coordinates for classical damping, physical coordinates otherwise."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from ..model.model import Model
from .excitation import Load, load_matrix
from .kernel_args import KernelArgs, classical_modes, spring_args
from .sensors import Sensor, output_matrices


def stability_limit(beta: float, gamma: float) -> float:
    """Largest stable ω·dt of Newmark (inf when unconditionally stable: 2β ≥ γ ≥ ½)."""
    if 2 * beta >= gamma:
        return float("inf")
    return 1.0 / np.sqrt(gamma / 2 - beta)


def newmark_args(model: Model, loads: Sequence[Load], sensors: Sequence[Sensor], *, path: str,
                 max_mode_hz: float | None, load_scale: float) -> KernelArgs:  # fmt: skip
    """Kernel inputs of :mod:`tbmcal.kernels.newmark` for ``model``: the modal path when the
    damping is classical (and ``path`` allows it), else the dense one."""
    B = load_matrix(model, loads, load_scale)
    S, kind, D = output_matrices(model, sensors, loads)
    nl = model.nonlinear_springs()
    dt, beta, gamma = model.dt, model.beta, model.gamma
    w, phi, diag, M, C, K = classical_modes(model, path)
    limit = stability_limit(beta, gamma)
    common = dict(
        spring_args(kind, nl),
        Dy=D,
        limit_exceeded=bool(w.max() * dt > limit),
        wdt=float(w.max() * dt),
        limit=limit,
    )
    path = "modal" if diag is not None else "dense"
    if path == "modal":
        keep = slice(None)
        if max_mode_hz is not None:
            keep = w / (2 * np.pi) <= max_mode_hz
        ph = phi[:, keep]
        return KernelArgs(
            "modal",
            dict(
                common,
                kq=w[keep] ** 2,
                cq=diag[keep],
                Bq=ph.T @ B,
                Cy=S @ ph,
                Gq=nl.gauges @ ph,
            ),
        )
    Smat = M + gamma * dt * C + beta * dt * dt * K
    lu = np.linalg.inv(Smat)
    m = np.diag(M)
    W = lu @ nl.gauges.T
    return KernelArgs(
        "dense",
        dict(
            common,
            SK=lu @ K,
            SC=lu @ C,
            SB=lu @ B,
            MB=B / m[:, None],
            MG=nl.gauges.T / m[:, None],
            Cy=S,
            G=nl.gauges,
            W=W,
            H=beta * dt * dt * nl.gauges @ W,
        ),
    )


def pad_modes(prepared: list[KernelArgs]) -> None:
    """Give every set the same number of modes (``max_mode_hz`` may keep different counts).

    A padded mode has zero stiffness, damping, load, output and nonlinear gauge, so it stays
    at rest and changes nothing.
    """
    n = max(a.args["kq"].size for a in prepared)
    for a in prepared:
        extra = n - a.args["kq"].size
        if extra:
            g = a.args
            g["kq"] = np.concatenate([g["kq"], np.zeros(extra)])
            g["cq"] = np.concatenate([g["cq"], np.zeros(extra)])
            g["Bq"] = np.vstack([g["Bq"], np.zeros((extra, g["Bq"].shape[1]))])
            g["Cy"] = np.hstack([g["Cy"], np.zeros((g["Cy"].shape[0], extra))])
            g["Gq"] = np.hstack([g["Gq"], np.zeros((g["Gq"].shape[0], extra))])
