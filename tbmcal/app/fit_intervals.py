"""The 95 % intervals of a fit's parameters, by ``calibrate.uncertainty.method``.

``laplace`` (tbmcal.calibration.uncertainty) at the optimum, widened by the bias the step
model.dt puts on the estimates (a rerun at dt/2; none with the exact integrator on a linear
model, which has no step error); ``mcmc`` (tbmcal.calibration.mcmc) samples
the same noise model with the bounds as the prior, resumable from ``mcmc_state.npz``; ``auto``
is laplace, and mcmc when the posterior may be far from Gaussian and sampling's predicted cost
(tbmcal.calibration.uncertainty.mcmc_cost_s) is within the interval budget
(uncertainty.interval_budget_s: 10 s plus 10 % of the fit's predicted cost).
"""

from __future__ import annotations

import copy
from collections.abc import Callable
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np

from ..calibration import mcmc
from ..calibration import uncertainty as uq
from ..calibration.identifiability import Identifiability
from ..calibration.uncertainty import Uncertainty
from ..exceptions import TbmcalError
from ..model import modal_analysis
from .fit_problem import Problem, build_problem


def evaluation_shape(problem: Problem) -> list[uq.ConditionShape]:
    """What one evaluation of the problem's objective computes, per condition (the inputs of
    the uncertainty module's cost model)."""
    obj = problem.objective
    model_metric = bool(obj.targets.kind.model)
    out = []
    for c in obj.conditions:
        cmp = getattr(c, "comparison", None)
        resampled = getattr(cmp, "method", "same") not in ("same", "copy")
        out.append(uq.ConditionShape(
            steps=int(c.solver.t.size), dofs=int(c.solver.model.n_dofs),
            sensors=len(c.sensors), nonlinear=int(c.solver.n_nonlinear),
            simulated=not model_metric, resampled=resampled and not model_metric,
        ))  # fmt: skip
    return out


def intervals(
    problem: Problem,
    x: np.ndarray,
    J: np.ndarray,
    r: np.ndarray,
    ident: Identifiability,
    residuals_batch: Callable[[np.ndarray], np.ndarray],
    seed: Any,
    run_dir: Path | None,
    *,
    finished: bool = True,
    fit_evaluations: int = 0,
) -> Uncertainty:
    """The parameters' intervals by ``calibrate.uncertainty.method`` (auto: laplace, and mcmc
    when the posterior may be far from Gaussian and sampling's predicted cost is within the
    interval budget of a fit of ``fit_evaluations``). run_dir: where mcmc keeps its chain (None:
    nowhere); not finished (an interrupted fit): laplace only."""
    space, obj = problem.space, problem.objective
    spec = problem.calibrate.uncertainty
    blocks = None
    if obj.targets.kind.waveform:  # one block of samples per sensor and condition
        blocks = [c.measured.shape[1] for c in obj.conditions for _ in c.sensors]
    base = uq.laplace(space.free_names, x, J, r, space.from_unit, blocks=blocks,
                      undetermined=ident.undetermined)  # fmt: skip
    warns = list(base.warnings)
    fs = [c.fs for c in obj.conditions if c.fs]
    model = problem.scenarios[0].model
    free = [space[n] for n in space.free_names]
    lo_b, hi_b = np.array([p.lo for p in free]), np.array([p.hi for p in free])
    bias = np.zeros(space.dim)
    solver = obj.conditions[0].solver
    if solver.integrator == "exact" and not solver.n_nonlinear:  # no step error to measure
        base = base.replace(extra={"discretisation": {"dt": model.dt, "integrator": "exact",
                                                      "bias_pct": None}})  # fmt: skip
    elif fs and not obj.targets.kind.model:
        bias = step_bias(problem, x, J, r)
        base = uq.widen(base, bias, lo_b, hi_b)
        pct = {n: round(100 * float(b), 6) for n, b in zip(space.free_names, bias, strict=True)}
        base = base.replace(extra={"discretisation": {"dt": model.dt, "bias_pct": pct}})
        if np.max(np.abs(bias)) > uq.DISCRETISATION_LIMIT:
            worst = max(pct, key=lambda n: abs(pct[n]))
            warns.append(
                f"the step model.dt = {model.dt:g} s biases the estimates (up to "
                f"{pct[worst]:+.2g} % on {worst}, from a rerun at dt/2); the intervals include "
                "it, a smaller model.dt removes it"
            )
    n_walkers = spec.n_walkers or mcmc.default_walkers(space.dim)
    shape = evaluation_shape(problem)
    cost_s = uq.mcmc_cost_s(shape, n_walkers, spec.n_steps)
    budget_s = uq.interval_budget_s(shape, fit_evaluations)
    cost = {"predicted_s": round(cost_s, 3), "budget_s": round(budget_s, 3),
            "walkers": int(n_walkers), "steps": int(spec.n_steps)}  # fmt: skip
    base = base.replace(extra={**base.extra, "mcmc_cost": cost})
    method, reason = spec.method, "configured"
    if not finished and method != "laplace":
        method, reason = "laplace", "the fit did not finish: laplace only"
    if method == "auto":
        why = uq.needs_sampling(base, x, ident.correlation)
        if not why:
            method = "laplace"
            reason = "auto: near-Gaussian (nothing near a bound, no strong correlation)"
        elif cost_s > budget_s:
            method = "laplace"
            reason = f"auto: {'; '.join(why)}; mcmc would take about {cost_s:.3g} s, over "
            reason += f"the {budget_s:.3g} s budget (10 s + 10 % of the fit)"
        else:
            method = "mcmc"
            reason = f"auto: {'; '.join(why)} (mcmc about {cost_s:.3g} s of {budget_s:.3g} s)"
    if method == "laplace":
        return base.replace(reason=reason, warnings=tuple(warns))
    m, s2 = base.n_residuals, base.noise_std**2
    beta = base.n_effective / m / max(s2, 1e-300)

    def log_prob_batch(X: np.ndarray) -> np.ndarray:
        X = np.atleast_2d(np.asarray(X, dtype=float))
        out = np.full(X.shape[0], -np.inf)
        inside = np.all((X >= 0.0) & (X <= 1.0), axis=1)
        if inside.any():
            R = residuals_batch(X[inside])
            out[inside] = -0.5 * beta * np.sum(R**2, axis=1)
        return out

    state = run_dir / "mcmc_state.npz" if run_dir is not None else None
    cov = uq.unit_covariance(base, ident.correlation)  # the walkers start from the Laplace fit
    kw = {"n_walkers": spec.n_walkers, "n_steps": spec.n_steps, "init_scale": cov,
          "seed": seed if isinstance(seed, int) else None}  # fmt: skip
    try:
        post = mcmc.sample(log_prob_batch, np.asarray(x, dtype=float), checkpoint=state, **kw)
    except ValueError:
        if state is None or not state.exists():
            raise
        state.unlink()  # another run's chain (other optimum or settings): sample afresh
        post = mcmc.sample(log_prob_batch, np.asarray(x, dtype=float), checkpoint=state, **kw)
    u = uq.from_samples(space.free_names, x, post.samples, space.from_unit, base)
    u = uq.widen(u, bias, lo_b, hi_b)
    rhat = np.nan_to_num(np.asarray(post.rhat, dtype=float), nan=np.inf)
    if rhat.size and rhat.max() > 1.1:
        warns.append(f"mcmc has not converged (max R-hat {rhat.max():.3g} > 1.1): raise "
                     "calibrate.uncertainty.n_steps")  # fmt: skip
    extra = {**base.extra, "mcmc": post.to_dict()}
    return u.replace(reason=reason, warnings=tuple(warns), extra=extra)


def step_bias(problem: Problem, x: np.ndarray, J: np.ndarray, r: np.ndarray) -> np.ndarray:
    """Relative bias (n,) the step model.dt puts on each free parameter's estimate: the residuals
    rerun at dt/2 give the discretisation error of the signals (Richardson, second order:
    e(dt) ≈ 4/3 (r(dt) − r(dt/2))), mapped to the parameters by the Jacobian's pseudo-inverse.
    From the Newmark period error of the highest mode below Nyquist when the rerun fails."""
    space, obj = problem.space, problem.objective
    dt = problem.scenarios[0].model.dt
    try:
        data = copy.deepcopy(dict(problem.config.data))
        data["model"]["dt"] = dt / 2
        fine = build_problem(replace(problem.config, data=data))
        ev = fine.objective.evaluate([space.targets(x)])[0]
        if not ev.ok or ev.residuals.shape != r.shape:
            raise ValueError(ev.message or "another residual size")
    except (TbmcalError, ValueError, KeyError, TypeError):
        model = problem.scenarios[0].model_for(space.targets(x))[0]
        fs = min(c.fs for c in obj.conditions)
        rel = uq.discretisation_bias(dt, modal_analysis(model).frequencies_hz, 0.5 * fs)
        return np.full(space.dim, rel)
    shift = np.linalg.pinv(J) @ (4.0 / 3.0 * (r - ev.residuals))
    v0 = space.from_unit(x)
    v1 = space.from_unit(np.clip(x + shift, 0.0, 1.0))
    with np.errstate(divide="ignore", invalid="ignore"):
        rel = np.where(v0 != 0, v1 / v0 - 1.0, 0.0)
    return np.nan_to_num(rel)
