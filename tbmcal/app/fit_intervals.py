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
from typing import TYPE_CHECKING, Any

import numpy as np

from ..calibration import basins, mcmc
from ..calibration import uncertainty as uq
from ..calibration.identifiability import Identifiability
from ..calibration.uncertainty import Uncertainty
from ..exceptions import TbmcalError
from ..model import modal_analysis
from .fit_problem import Problem, build_problem

if TYPE_CHECKING:
    from .fit_post import BestPoint

#: least-squares evaluations of a modal objective from the best point (cheap: no simulation)
MODAL_POLISH_EVALS = 40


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


def waveform_blocks(problem: Problem) -> list[int] | None:
    """The residual vector's runs of consecutive samples of a waveform target (one per sensor
    and condition), None for other targets."""
    obj = problem.objective
    return obj.targets.kind.residual_blocks(obj.conditions)


def intervals(
    problem: Problem,
    best: BestPoint,
    J: np.ndarray,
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
    interval budget of a fit of ``fit_evaluations``) at the best point (its residuals r; J:
    their Jacobian in the unit cube). run_dir: where mcmc keeps its chain (None: nowhere); not
    finished (an interrupted fit): laplace only."""
    space, obj = problem.space, problem.objective
    spec = problem.calibrate.uncertainty
    x, r = best.x, best.after.residuals
    base = uq.laplace(space.free_names, x, J, r, space.from_unit, blocks=waveform_blocks(problem),
                      undetermined=ident.undetermined)  # fmt: skip
    warns = list(base.warnings)
    base, bias = _discretisation(problem, best, J, base, warns)
    if obj.targets.kind.jackknife_intervals():
        base, note = modal_jackknife(problem, x, base)
        base = base.replace(extra={**base.extra, "jackknife": note})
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
    u, extra = _sample(problem, x, base, ident, residuals_batch, seed, run_dir, bias, warns)
    return u.replace(reason=reason, warnings=tuple(warns), extra=extra)


def _discretisation(
    problem: Problem, best: BestPoint, J: np.ndarray, base: Uncertainty, warns: list[str]
) -> tuple[Uncertainty, np.ndarray]:
    """The Laplace intervals widened by the step model.dt's bias (none with the exact
    integrator on a linear model); the bias (relative, per free parameter) too. A bias over
    the limit adds its warning to ``warns``."""
    space, obj = problem.space, problem.objective
    model = problem.scenarios[0].model
    free = [space[n] for n in space.free_names]
    lo_b, hi_b = np.array([p.lo for p in free]), np.array([p.hi for p in free])
    bias = np.zeros(space.dim)
    solver = obj.conditions[0].solver
    if solver.integrator == "exact" and not solver.n_nonlinear:  # no step error to measure
        base = base.replace(extra={"discretisation": {"dt": model.dt, "integrator": "exact",
                                                      "bias_pct": None}})  # fmt: skip
    elif any(c.fs for c in obj.conditions) and not obj.targets.kind.model:
        bias = step_bias(problem, best, J)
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
    return base, bias


def _sample(
    problem: Problem,
    x: np.ndarray,
    base: Uncertainty,
    ident: Identifiability,
    residuals_batch: Callable[[np.ndarray], np.ndarray],
    seed: Any,
    run_dir: Path | None,
    bias: np.ndarray,
    warns: list[str],
) -> tuple[Uncertainty, dict[str, Any]]:
    """The mcmc intervals (the Laplace noise model, the bounds as the prior, the walkers
    started from the Laplace fit, the chain kept in run_dir's mcmc_state.npz), widened by the
    step bias; and the extra record. Non-convergence adds its warning to ``warns``."""
    space, spec = problem.space, problem.calibrate.uncertainty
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
    free = [space[n] for n in space.free_names]
    lo_b, hi_b = np.array([p.lo for p in free]), np.array([p.hi for p in free])
    u = uq.from_samples(space.free_names, x, post.samples, space.from_unit, base)
    u = uq.widen(u, bias, lo_b, hi_b)
    rhat = np.nan_to_num(np.asarray(post.rhat, dtype=float), nan=np.inf)
    if rhat.size and rhat.max() > 1.1:
        warns.append(f"mcmc has not converged (max R-hat {rhat.max():.3g} > 1.1): raise "
                     "calibrate.uncertainty.n_steps")  # fmt: skip
    return u, {**base.extra, "mcmc": post.to_dict()}


def step_bias(problem: Problem, best: BestPoint, J: np.ndarray) -> np.ndarray:
    """Relative bias (n,) the step model.dt puts on each free parameter's estimate: the residuals
    rerun at dt/2 give the discretisation error of the signals (Richardson, second order:
    e(dt) ≈ 4/3 (r(dt) − r(dt/2))), mapped to the parameters by the Jacobian's pseudo-inverse.
    From the Newmark period error of the highest mode below Nyquist when the rerun fails."""
    space, obj = problem.space, problem.objective
    x, r = best.x, best.after.residuals
    dt = problem.scenarios[0].model.dt
    try:
        data = copy.deepcopy(dict(problem.config.data))
        data["model"]["dt"] = dt / 2
        fine = build_problem(replace(problem.config, data=data))
        ev = fine.objective.evaluate([best.targets])[0]
        if not ev.ok or ev.residuals.shape != r.shape:
            raise ValueError(ev.message or "another residual size")
    except (TbmcalError, ValueError, KeyError, TypeError):
        fs = min(c.fs for c in obj.conditions)
        rel = uq.discretisation_bias(dt, modal_analysis(best.model).frequencies_hz, 0.5 * fs)
        return np.full(space.dim, rel)
    shift = np.linalg.pinv(J) @ (4.0 / 3.0 * (r - ev.residuals))
    v0 = space.from_unit(x)
    v1 = space.from_unit(np.clip(x + shift, 0.0, 1.0))
    with np.errstate(divide="ignore", invalid="ignore"):
        rel = np.where(v0 != 0, v1 / v0 - 1.0, 0.0)
    return np.nan_to_num(rel)


#: a determined parameter correlated this strongly with an undetermined one is not determined
#: either: its local interval is only conditional on the other's value
TIED = 0.99


def global_confidence(
    problem: Problem,
    unc: Uncertainty,
    ident: Identifiability,
    best: BestPoint,
    phases: list[dict[str, Any]],
    residuals_batch: Callable[[np.ndarray], np.ndarray],
    modal: Any = None,
) -> tuple[Uncertainty, list[str]]:
    """The local intervals ``unc`` made global (calibration.basins): parameters tied to an
    undetermined one, or moved by another basin that fits within the noise, are not determined
    (their intervals cover both); the estimate on the identified modes alone (``modal``: the
    modal stand-in problem of a waveform or PSD target), where it lies outside the local
    interval, widens it (model form); the best point's noise floor (a waveform's) feeds the
    model-form rule of calibration.basins. Returns the intervals and the verdict's reasons."""
    space = problem.space
    x, r, f_best, floor = best.x, best.after.residuals, best.after.objective, best.floor
    names = list(unc.names)
    warns = list(unc.warnings)
    unc = _tied(problem, unc, ident, warns)
    cands = basins.end_points(phases)
    jack = unc.extra.get("jackknife") or {}
    local = None
    if "estimates" in jack:  # the block estimates are candidates too, judged on the local std
        cands += [(np.asarray(e, dtype=float), np.nan) for e in jack["estimates"]]
        local = np.array([jack["local_unit_std"][n] for n in names])
    blocks = waveform_blocks(problem)
    if blocks is not None and sum(blocks) != r.size:
        blocks = None
    rivals = basins.find_rivals(unc, x, r, f_best, cands, residuals_batch, local, blocks, floor)
    rivals += basins.near_rivals(unc, x, r, f_best, cands, residuals_batch, local,
                                 _polish(problem))  # fmt: skip
    form = [rv for rv in rivals if rv.by_form]
    if modal is not None and form:  # the identified modes must not prefer the best either
        F = np.asarray(modal.evaluate_batch(np.array([x] + [rv.x for rv in form])), dtype=float)
        rejected = {id(rv) for rv, f in zip(form, F[1:], strict=True) if not f <= F[0]}
        rivals = [rv for rv in rivals if id(rv) not in rejected]
    reasons = basins.rival_reasons(rivals, names, space.from_unit, x, f_best)
    if rivals:
        unc = basins.cover(unc, [rv.x for rv in rivals], space.from_unit,
                           [rv.differs for rv in rivals], undetermined=True)  # fmt: skip
    if modal is not None:
        unc = _model_form(problem, best, unc, modal, warns)
    if rivals:
        unc = unc.replace(extra={**unc.extra, "basins": [
            {"objective": rv.objective, "statistic": round(rv.statistic, 6),
             "block_t": None if rv.block_t is None else round(rv.block_t, 4),
             "parameters": dict(zip(names, map(float, space.from_unit(rv.x)), strict=True)),
             "differs": list(rv.differs)} for rv in rivals]})  # fmt: skip
    return unc.replace(warnings=tuple(warns)), reasons


def _polish(problem: Problem) -> Callable[[np.ndarray], np.ndarray] | None:
    """A local search on the full objective from a point (unit cube), where an evaluation
    simulates nothing (a model metric: the modes); None otherwise."""
    if not problem.objective.targets.kind.model:
        return None
    from ..calibration.evaluations import Evaluations
    from ..calibration.objective import PENALTY
    from ..calibration.optimizers.least_squares import LeastSquares

    space = problem.space
    ev = Evaluations(space, problem.objective.batch_fn, residuals=True, penalty=PENALTY)

    def run(x0: np.ndarray) -> np.ndarray:
        r = LeastSquares(max_evals=MODAL_POLISH_EVALS * (space.dim + 1)).minimize(ev, x0=x0)
        return np.asarray(r.x, dtype=float)

    return run


def _tied(problem: Problem, unc: Uncertainty, ident: Identifiability,
          warns: list[str]) -> Uncertainty:  # fmt: skip
    """A determined parameter tied to an undetermined one (|correlation| ≥ TIED) is not
    determined either: its interval becomes its bounds (each one's warning into ``warns``)."""
    space = problem.space
    names = list(unc.names)
    corr = np.nan_to_num(np.asarray(ident.correlation, dtype=float))
    tied = {}
    for j, nm in enumerate(names):
        if not unc.undetermined[j]:
            ties = [names[i] for i in range(len(names))
                    if unc.undetermined[i] and abs(corr[i, j]) >= TIED]  # fmt: skip
            if ties:
                tied[nm] = ties
    if tied:
        und = tuple(u or nm in tied for u, nm in zip(unc.undetermined, names, strict=True))
        lo = np.array(
            [space[n].lo if n in tied else v for n, v in zip(names, unc.lower, strict=True)]
        )
        hi = np.array(
            [space[n].hi if n in tied else v for n, v in zip(names, unc.upper, strict=True)]
        )
        std = np.where([n in tied for n in names], np.nan, unc.std)
        unc = unc.replace(undetermined=und, lower=lo, upper=hi, std=std)
        for nm, ties in tied.items():
            warns.append(f"{nm} is tied to the undetermined {', '.join(ties)} (|correlation| ≥ "
                         f"{TIED}): not determined either; its interval is its bounds")  # fmt: skip
    return unc


def _model_form(
    problem: Problem, best: BestPoint, unc: Uncertainty, modal: Any, warns: list[str]
) -> Uncertainty:
    """The intervals widened to cover the identified modes' own estimate x_m (``modal``: the
    stand-in's evaluation log) where it lies outside them for a parameter that moves the
    modes; and on both sides (x ± |x_m − x|) where the gap is more than the noise of both
    estimates explains: |x_m − x| > 1.96 sqrt(σ_w² + σ_m²) in the unit cube, σ_w the local
    standard error, σ_m the modes' estimate's own (the block jackknife of the modal stand-in).
    Then the two estimates disagree for a reason the model does not carry (its form), and
    which side the truth lies on is not known; a gap within the noise is identification noise
    and only the one side is covered. Each warning goes into ``warns``."""
    space, x = problem.space, best.x
    names = list(unc.names)
    xm = _modal_estimate(modal, x)
    gap = [nm for nm in basins.model_form_gap(unc, x, xm)
           if _moves_modes(problem, best, xm, nm)]  # fmt: skip
    if not gap:
        return unc
    both, sd_m = _beyond_noise(problem, unc, x, xm, gap)
    mirror = np.clip(2.0 * np.asarray(x) - xm, 0.0, 1.0)
    unc = basins.cover(unc, [xm, mirror], space.from_unit, [gap, both], undetermined=False)
    vm, vb = space.from_unit(xm), space.from_unit(x)
    what = ", ".join(f"{nm} {vm[names.index(nm)]:.4g} against {vb[names.index(nm)]:.4g}"
                     for nm in gap)  # fmt: skip
    side = (f"; {', '.join(both)} on both sides: the gap is beyond what the noise of both "
            "estimates explains" if both else "")  # fmt: skip
    warns.append(f"model form: the identified modes alone give {what}, outside the local "
                 f"intervals; the intervals are widened to cover them{side} (conditional on "
                 "the model)")  # fmt: skip
    extra = {**unc.extra, "model_form": list(gap), "model_form_both_sides": list(both),
             "modal_estimate": {nm: float(vm[names.index(nm)]) for nm in gap}}  # fmt: skip
    if sd_m is not None:
        extra["modal_estimate_unit_std"] = {nm: float(sd_m[names.index(nm)]) for nm in gap}
    return unc.replace(extra=extra)


def _beyond_noise(
    problem: Problem, unc: Uncertainty, x: np.ndarray, xm: np.ndarray, gap: list[str]
) -> tuple[list[str], np.ndarray | None]:
    """The parameters of ``gap`` whose modal estimate xm lies beyond the noise of both
    estimates (see _model_form), and σ_m (unit cube; None where fewer than 3 blocks give
    modes: then none is)."""
    from .model_metrics import _stand_in

    est = block_estimates(problem, _stand_in("modal", problem.objective.targets), xm)
    if len(est) < 3:
        return [], None
    sd_m = jackknife_std(np.array(est))
    sd_w = np.nan_to_num(np.asarray(unc.unit_std, dtype=float), nan=0.0)
    names = list(unc.names)
    both = [nm for nm in gap
            if abs(xm[names.index(nm)] - x[names.index(nm)])
            > 1.96 * np.hypot(sd_w[names.index(nm)], sd_m[names.index(nm)])]  # fmt: skip
    return both, sd_m


def _modal_estimate(modal: Any, x: np.ndarray) -> np.ndarray:
    """The optimum of the identified modes alone in the best point's basin: bounded least
    squares on the modal stand-in started at x (unit cube)."""
    from ..calibration.optimizers.least_squares import LeastSquares

    n = int(np.size(x))
    r = LeastSquares(max_evals=MODAL_POLISH_EVALS * (n + 1)).minimize(modal, x0=np.asarray(x))
    return np.clip(np.asarray(r.x, dtype=float), 0.0, 1.0)


def _moves_modes(problem: Problem, best: BestPoint, xm: np.ndarray, name: str) -> bool:
    """Whether setting parameter ``name`` to its modal estimate changes the best model's
    natural frequencies (a load scale or a damping ratio does not: the modes say nothing of
    it)."""
    space = problem.space
    j = list(space.free_names).index(name)
    x2 = np.array(best.x, dtype=float)
    x2[j] = xm[j]
    sc = problem.scenarios[0]
    f0 = modal_analysis(best.model).frequencies_hz
    f1 = modal_analysis(sc.model_for(space.targets(x2))[0]).frequencies_hz
    return f0.shape != f1.shape or bool(np.any(np.abs(f1 - f0) > 1e-9 * np.abs(f0).max()))


#: the modal metric's record is cut into this many blocks for its jackknife intervals
MODAL_BLOCKS = 8


def modal_jackknife(
    problem: Problem, x: np.ndarray, base: Uncertainty
) -> tuple[Uncertainty, dict[str, Any]]:
    """The ``modal`` metric's intervals by the block jackknife (Künsch, "The jackknife and the
    bootstrap for general stationary observations", Ann. Stat. 17(3), 1989): the segment is cut
    into K = MODAL_BLOCKS consecutive blocks, the modes identified on the record without each
    block in turn give one estimate each (bounded least squares from x, cheap: no simulation),
    and their spread gives the variance (K − 1)/K Σ (θ_i − θ̄)² of the full record's estimate;
    each interval is at least x ± t_{K−1} × that standard error (Student's t). The misfit of a
    few identified frequencies and shapes is a poor noise estimate (few residuals, biased
    identification); the jackknife measures what the logs' noise and the identification do to
    the estimate. Fewer than 3 usable blocks: the Laplace intervals alone."""
    from scipy.stats import t as student

    space = problem.space
    est = block_estimates(problem, problem.objective.targets, x)
    if len(est) < 3:
        return base, {"blocks": MODAL_BLOCKS, "used": len(est)}
    E = np.array(est)
    sd = jackknife_std(E)
    t = float(student.ppf(0.975, len(est) - 1))
    out = uq.at_least(base, x, sd, space.from_unit, t)
    return out, {"blocks": MODAL_BLOCKS, "used": len(est), "t": round(t, 4),
                 "local_unit_std": dict(zip(space.free_names, map(float, base.unit_std),
                                            strict=True)),
                 "estimates": E.tolist(),
                 "unit_std": dict(zip(space.free_names, map(float, sd), strict=True))}  # fmt: skip


def jackknife_std(E: np.ndarray) -> np.ndarray:
    """The block jackknife's standard error (n,) of the full record's estimate from the K
    leave-one-block-out estimates E (K, n): sqrt((K − 1)/K Σ (θ_i − θ̄)²)."""
    k = E.shape[0]
    return np.sqrt((k - 1) / k * np.sum((E - E.mean(axis=0)) ** 2, axis=0))


def block_estimates(problem: Problem, targets: Any, x: np.ndarray) -> list[np.ndarray]:
    """The estimates (unit cube) on the modes identified in the record without each of its
    MODAL_BLOCKS blocks in turn, ``targets`` a modal metric's (the fit's own, or the modal
    stand-in's of a waveform target): bounded least squares from x on each block's modes. A
    block whose modes cannot be identified is left out."""
    import dataclasses
    import warnings

    from ..calibration.evaluations import Evaluations
    from ..calibration.metric_kinds.modal import condition_modes, objective_on
    from ..calibration.objective import PENALTY
    from ..calibration.optimizers.least_squares import LeastSquares
    from .model_metrics import measured_io

    obj, space = problem.objective, problem.space
    ios = [measured_io(sc, targets.band_hz) for sc in problem.scenarios]
    est = []
    for k in range(MODAL_BLOCKS):
        modes = []
        for io in ios:
            n = io.y.shape[1]
            keep = np.ones(n, dtype=bool)  # the record without its k-th block
            keep[k * n // MODAL_BLOCKS : (k + 1) * n // MODAL_BLOCKS] = False
            block = dataclasses.replace(io, y=io.y[:, keep], u=io.u[:, keep])
            try:
                with warnings.catch_warnings():
                    warnings.simplefilter("ignore")  # the full record's notes are given once
                    m = condition_modes(block, output_only=targets.output_only)
            except (ValueError, np.linalg.LinAlgError):
                m = None
            if m is None or not len(m):
                break
            modes.append(m)
        else:
            mo = objective_on(obj.conditions, ios, modes, targets)
            ev = Evaluations(space, mo.batch_fn, residuals=True, penalty=PENALTY)
            r = LeastSquares(max_evals=MODAL_POLISH_EVALS * (space.dim + 1)).minimize(ev, x0=x)
            est.append(np.asarray(r.x, dtype=float))
    return est
