"""The ``tbmcal`` command line. Exit codes: 0 done, 1 bad input, 2 usage, 3 run failed."""

from __future__ import annotations

import argparse
import errno
import json
import os
import sys
import warnings
from collections.abc import Mapping, Sequence
from typing import Any

from . import __version__
from ._io import json_default
from .calibration.optimizers import NAMES, REGISTRY
from .rundir_schema import evaluations_text

EXIT_OK, EXIT_INPUT, EXIT_USAGE, EXIT_FAILED = 0, 1, 2, 3


def _common(
    p: argparse.ArgumentParser,
    out: str = "run directory (default: reports/<name>/)",
    seed: bool = True,
) -> None:
    p.add_argument("--out", metavar="DIR", help=out)
    p.add_argument(
        "--overwrite",
        action="store_true",
        help="write into a folder holding files tbmcal did not write, or the inputs' folder",
    )
    if seed:
        p.add_argument("--seed", type=int, help="random seed (overrides calibrate.seed)")
    p.add_argument("--quiet", action="store_true", help="no progress, only errors")
    p.add_argument("--json", action="store_true", help="machine-readable summary on stdout")
    p.add_argument("--debug", action="store_true", help="show tracebacks")


class _Parser(argparse.ArgumentParser):
    """argparse with the CLI's one-line errors: ``tbmcal: error: fit: argument --seed: ...``
    and a pointer to ``--help`` (exit 2), instead of the usage block plus a second line."""

    def error(self, message: str):
        sub = self.prog.split(" ", 1)[1] if " " in self.prog else ""
        where = f"{sub}: " if sub else ""
        self.exit(
            EXIT_USAGE,
            f"tbmcal: error: {where}{message} (see `{self.prog} --help`)\n",
        )


def parser() -> argparse.ArgumentParser:
    ap = _Parser(prog="tbmcal", description=__doc__)
    ap.add_argument("--version", action="version", version=f"tbmcal {__version__}")
    sub = ap.add_subparsers(dest="command", required=True, metavar="COMMAND")

    p = sub.add_parser(
        "simulate", help="run the model once, write simulated.csv, rms.csv and loads.csv"
    )
    p.add_argument("config")
    p.add_argument("--params", metavar="YAML", help="calibrated.yaml or {name: value} YAML")
    p.add_argument(
        "--condition", type=int, metavar="N", help="which measurement of a list (default 1)"
    )
    _common(p)

    p = sub.add_parser(
        "modal", help="natural frequencies, damping and dominant DOF per mode, write modes.csv"
    )
    p.add_argument("config")
    p.add_argument("--params", metavar="YAML", help="calibrated.yaml or {name: value} YAML")
    _common(p)

    p = sub.add_parser("identify", help="modes the measured logs contain, measured_modes.csv")
    p.add_argument("config")
    p.add_argument(
        "--output-only", action="store_true", help="ignore a measured excitation (SSI-cov)"
    )
    p.add_argument("--fmin", type=float, metavar="HZ", help="band start (default: the filter's)")
    p.add_argument("--fmax", type=float, metavar="HZ", help="band end (default: the filter's)")
    p.add_argument(
        "--condition", type=int, metavar="N", help="which measurement of a list (default 1)"
    )
    _common(p, seed=False)

    p = sub.add_parser("fit", help="calibrate: write calibrated.yaml, errors, history, fit.json")
    p.add_argument("config")
    p.add_argument("--optimizer", metavar="NAME", help=", ".join(NAMES))
    p.add_argument("--max-evals", type=int, metavar="N", help="evaluation budget")
    p.add_argument("--workers", type=int, metavar="N", help="threads of the batch kernels")
    p.add_argument("--resume", action="store_true", help="continue an interrupted fit")
    p.add_argument("--storage", metavar="URL", help="optuna storage (sqlite:///..., journal:PATH)")
    _common(p)

    p = sub.add_parser("check", help="validate the config and data without running a fit")
    p.add_argument("config")
    p.add_argument(
        "--expand",
        action="store_true",
        help="print the explicit model (bodies, springs, ...) of a template",
    )
    _common(p)

    p = sub.add_parser("report", help="render report.html and report.md for a run directory")
    p.add_argument("run_dir")
    _common(p, out="where to write (default: RUN_DIR)", seed=False)

    p = sub.add_parser("batch", help="recalibrate on every log in DATA_DIR; summary and drift")
    p.add_argument("config")
    p.add_argument("data_dir")
    p.add_argument("--pattern", metavar="GLOB", help="which logs (default: batch.pattern, *.csv)")
    p.add_argument("--workers", type=int, default=1, metavar="N", help="logs in parallel")
    p.add_argument("--scheduler", metavar="ADDRESS", help="Dask scheduler, tcp://HOST:PORT")
    p.add_argument("--max-evals", type=int, metavar="N", help="evaluation budget per cold fit")
    p.add_argument("--resume", action="store_true", help="continue an interrupted batch")
    p.add_argument("--force", action="store_true", help="recalibrate logs already done")
    p.add_argument("--watch", action="store_true", help="keep polling DATA_DIR for new logs")
    p.add_argument("--no-report", action="store_true", help="do not render the batch report")
    _common(p)

    p = sub.add_parser("sweep", help="RMS per sensor over values of one parameter; sweep.csv/png")
    p.add_argument("config")
    p.add_argument(
        "--param",
        required=True,
        metavar="NAME",
        help="a model value or template parameter (k_adl1, cutterhead.mass), a generator key "
        "(penetration_mm, soft_share) or excitation[i].KEY",
    )
    p.add_argument(
        "--values",
        required=True,
        metavar="V1,V2,...",
        help="comma-separated values in the parameter's unit (negative first: --values=-1,2)",
    )
    p.add_argument(
        "--params",
        metavar="PATH",
        help="calibrated values: calibrated.yaml, {name: value} YAML or a calibrated run "
        "directory (fit.json: each RMS also gets a 95%% band from the fit's intervals)",
    )
    p.add_argument(
        "--draws",
        type=int,
        default=50,
        metavar="N",
        help="parameter sets drawn from the fit for the bands (default 50)",
    )
    _common(p, out="where to write (default: reports/<name>/sweep/)", seed=False)
    return ap


def main(argv: Sequence[str] | None = None) -> int:
    args = parser().parse_args(argv)
    if not args.debug:
        warnings.showwarning = _show_warning
    restore = _terminate_as_interrupt()
    if args.command == "fit":
        _announce_fit(args)
    try:
        from ._outdir import allow_overwrite

        _check_args(args)
        with allow_overwrite(args.overwrite):
            return COMMANDS[args.command](args)
    except KeyboardInterrupt:
        print("tbmcal: interrupted", file=sys.stderr)
        return EXIT_FAILED
    except BrokenPipeError:  # stdout closed early (`tbmcal ... | head`): not an error
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return EXIT_OK
    except OSError as exc:  # a file the command reads or writes: name it, in one line
        if args.debug:
            raise
        print(f"tbmcal: error: {os_error_text(exc)}", file=sys.stderr)
        return EXIT_FAILED if exc.errno in _RUN_ERRNOS else EXIT_INPUT
    except Exception as exc:  # noqa: BLE001 - one place turns errors into exit codes
        from .app.commands import SimulationFailed
        from .exceptions import ConfigError, TbmcalError

        if args.debug:
            raise
        if isinstance(exc, SimulationFailed):
            print(f"tbmcal: {exc}", file=sys.stderr)
            return EXIT_FAILED
        if isinstance(exc, TbmcalError):
            if (
                isinstance(exc, ConfigError)
                and exc.key == "--params"
                and getattr(args, "params", None)
            ):
                exc = ConfigError(exc.message, key="--params", file=str(args.params))
            print(f"tbmcal: error: {exc}", file=sys.stderr)
            return EXIT_INPUT
        if type(exc).__module__.split(".")[0] in ("sqlalchemy", "optuna"):
            first = (str(exc).strip().splitlines() or [type(exc).__name__])[0][:300]
            print(f"tbmcal: error: optuna storage: {first}", file=sys.stderr)
            return EXIT_FAILED
        print(
            f"tbmcal: internal error: {type(exc).__name__}: {exc} (rerun with --debug for "
            "the traceback)",
            file=sys.stderr,
        )
        return EXIT_FAILED
    finally:
        restore()


def _announce_fit(args) -> None:
    """The fit's first line, at once (stderr, on a terminal, not under --quiet): checking the
    options and importing the fit (the config and data modules, numpy, scipy, numba) and
    loading the config and its data take seconds before the fit's own progress line."""
    from ._progress import Progress

    Progress("fit", 1, "", False if args.quiet else None).say(
        f"loading {args.config} (config, data, model) …"
    )


#: errors of the machine, not of the input: the run failed (exit 3); any other OSError is a
#: path the user gave that cannot be read or written (exit 1)
_RUN_ERRNOS = {errno.ENOSPC, errno.EDQUOT, errno.EIO, errno.ENOMEM}


def os_error_text(exc: OSError) -> str:
    """One line for an OSError: the file, what went wrong, and for a full disk what to do."""
    what = exc.strerror or str(exc)
    what = {
        errno.EISDIR: f"expected a file, found a directory ({what})",
        errno.ENOTDIR: f"expected a folder on the path, found a file ({what})",
        errno.EROFS: f"cannot write there: {what}",
        errno.EACCES: f"permission denied ({what})",
    }.get(exc.errno or 0, what)
    where = f"{exc.filename}: " if exc.filename else ""
    if exc.filename2:
        where = f"{exc.filename} -> {exc.filename2}: "
    hint = ""
    if exc.errno in (errno.ENOSPC, errno.EDQUOT):
        hint = "; free some space, then rerun (a fit: with --resume)"
    return f"{where}{what} (errno {errno.errorcode.get(exc.errno or 0, exc.errno)}){hint}"


#: the package that provides a database driver module (what `pip install` needs)
_DRIVER_PACKAGES = {
    "MySQLdb": "mysqlclient",
    "pymysql": "PyMySQL",
    "mysql": "mysql-connector-python",
    "psycopg": "psycopg[binary]",
    "psycopg2": "psycopg2-binary",
    "asyncpg": "asyncpg",
    "pg8000": "pg8000",
    "oracledb": "oracledb",
    "pyodbc": "pyodbc",
}
#: --workers above this many times the cores is a typo, not a plan (each worker is a process
#: or a thread that wants a core)
WORKERS_PER_CORE = 4


def _check_args(args) -> None:
    """Options the commands would only fail on later (or silently accept): --out, --seed,
    --workers, --storage. ConfigError (exit 1) naming the option, expected and found."""
    from .config.schema import check_out_dir, check_seed
    from .exceptions import ConfigError

    if getattr(args, "out", None):
        check_out_dir(args.out, "--out")
    if getattr(args, "seed", None) is not None:
        check_seed(args.seed, "--seed")
    workers = getattr(args, "workers", None)
    if workers is not None:
        cores = os.cpu_count() or 1
        if not 1 <= workers <= WORKERS_PER_CORE * cores:
            raise ConfigError(
                f"expected 1 .. {WORKERS_PER_CORE * cores} ({WORKERS_PER_CORE} x the {cores} "
                f"cores of this machine), found {workers}",
                key="--workers",
            )
    if getattr(args, "storage", None):
        _check_storage(args.storage)
    if getattr(args, "max_evals", None) is not None and args.max_evals < 1:
        raise ConfigError(
            f"expected an evaluation budget >= 1, found {args.max_evals}", key="--max-evals"
        )
    if getattr(args, "optimizer", None) and args.optimizer not in REGISTRY:  # (or an alias)
        from ._validate import suggestion

        raise ConfigError(
            f"unknown optimizer {args.optimizer!r}; {suggestion(args.optimizer, NAMES)}",
            key="--optimizer",
        )


def _check_storage(url: str) -> None:
    """An optuna storage URL (journal:PATH, sqlite:///PATH or another database URL) whose
    database driver is installed."""
    from .config.storage import check_storage_file
    from .exceptions import ConfigError

    if url.startswith("journal:"):
        if not url[len("journal:") :]:
            raise ConfigError("expected journal:PATH, found no path", key="--storage")
        check_storage_file(url, "--storage")
        return
    try:
        from sqlalchemy.engine import make_url
        from sqlalchemy.exc import ArgumentError, NoSuchModuleError
    except ImportError:  # optuna brings SQLAlchemy; without it only journal: works
        raise ConfigError(
            f"a database storage needs SQLAlchemy (pip install sqlalchemy), found {url!r}; "
            "or use journal:PATH",
            key="--storage",
        ) from None
    expected = "journal:PATH, sqlite:///PATH or a database URL such as mysql://USER@HOST/DB"
    try:
        dialect = make_url(url).get_dialect()
    except ArgumentError:
        raise ConfigError(f"expected {expected}, found {url!r}", key="--storage") from None
    except NoSuchModuleError:
        scheme = url.split(":", 1)[0]
        raise ConfigError(
            f"unknown database '{scheme}' in {url!r}; expected {expected}", key="--storage"
        ) from None
    check_storage_file(url, "--storage")
    try:
        dialect.import_dbapi()
    except ImportError as exc:
        module = exc.name or str(exc)
        package = _DRIVER_PACKAGES.get(module.split(".")[0], module)
        raise ConfigError(
            f"{url.split(':', 1)[0]} storage needs the database driver '{module}', which is "
            f"not installed: pip install {package} (or use sqlite:///PATH or journal:PATH)",
            key="--storage",
        ) from None


def _terminate_as_interrupt():
    """SIGTERM (``kill``, a scheduler's stop) ends a command like Ctrl-C does: a fit writes
    fit.json with ``status: interrupted`` and ``--resume`` continues it. Returns a function
    that puts the previous handler back."""
    import signal
    import threading

    def interrupt(signum, frame):
        raise KeyboardInterrupt

    if threading.current_thread() is not threading.main_thread():
        return lambda: None
    previous = signal.signal(signal.SIGTERM, interrupt)
    return lambda: signal.signal(signal.SIGTERM, previous)


def _show_warning(message, category, filename, lineno, file=None, line=None):
    print(f"tbmcal: warning: {message}", file=sys.stderr)


def _params(args) -> dict | None:
    from .app.commands import read_params

    return read_params(args.params) if getattr(args, "params", None) else None


def _emit(args, payload: Mapping[str, Any], text: str) -> None:
    if args.json:
        print(json.dumps(payload, indent=2, default=json_default))
    elif not args.quiet:
        print(text)


def cmd_simulate(args) -> int:
    from .app.commands import simulate

    out = simulate(args.config, params=_params(args), out=args.out, condition_number=args.condition)
    lines = [f"{'sensor':<24} {'rms':>12}  units"]
    lines += [f"{n:<24} {v:>12.6g}  {out.units.get(n, '')}" for n, v in out.rms.items()]
    lines.append("wrote " + ", ".join(str(f) for f in out.files))
    payload = {
        "status": out.result.status,
        "path": out.result.path,
        "rms": out.rms,
        "units": out.units,
        "steps": int(out.result.time.size),
        "files": [str(f) for f in out.files],
    }
    _emit(args, payload, "\n".join(lines))
    return EXIT_OK


def cmd_modal(args) -> int:
    from .app.commands import modal

    modes = modal(args.config, params=_params(args), out=args.out)
    table = modes.table()
    lines = [f"{'mode':>4} {'f [Hz]':>10} {'zeta':>7}  {'dominant DOF':<22} {'body (kinetic)':<22}"]
    for r in table:
        lines.append(
            f"{r['index']:>4} {r['frequency_hz']:>10.4g} {r['damping_ratio']:>7.4f}  "
            f"{r['dominant_dof']:<22} {r['dominant_body']:<22}"
        )
    _emit(args, {"modes": table}, "\n".join(lines))
    return EXIT_OK


def cmd_identify(args) -> int:
    from .app.identify import identify

    modes = identify(
        args.config,
        out=args.out,
        output_only=args.output_only,
        fmin=args.fmin,
        fmax=args.fmax,
        condition=args.condition,
    )
    table = modes.table()
    lines = [f"{modes.method}: {len(table)} modes"]
    head = f"{'mode':>6} {'f [Hz]':>10} {'zeta [%]':>9} {'quality':>8}"
    lines.append(f"{head}  shape ({', '.join(modes.sensors)}), or why a line is forced")
    for r in [*table, *modes.forced]:
        shape = " ".join(f"{v:+.3f}" for v in r["shape"].values()) if "shape" in r else ""
        lines.append(
            f"{r.get('index', 'forced'):>6} {r['frequency_hz']:>10.4g} "
            f"{100 * r['damping_ratio']:>9.3f} {r['quality']:>8.2f}  {shape or r['reason']}"
        )
    for w in modes.warnings:
        print(f"tbmcal: warning: {w}", file=sys.stderr)
    payload = {"method": modes.method, "modes": table, "forced": list(modes.forced),
               "warnings": list(modes.warnings)}  # fmt: skip
    _emit(args, payload, "\n".join(lines))
    return EXIT_OK


def cmd_fit(args) -> int:
    from .app.fitting import FitInterrupted, fit

    try:
        res = fit(
            args.config,
            out=args.out,
            optimizer=args.optimizer,
            max_evals=args.max_evals,
            seed=args.seed,
            resume=args.resume,
            storage=args.storage,
            workers=args.workers,
            progress=None if not args.quiet else False,
        )
    except FitInterrupted as exc:
        print(f"tbmcal: {exc}", file=sys.stderr)
        return EXIT_FAILED
    s = res.summary
    if res.note:  # --resume on a finished fit: nothing done
        if s.get("status") == "ok":
            _emit(args, s, res.note)
            return EXIT_OK
        if args.json:
            _emit(args, s, "")
        print(f"tbmcal: {res.note}", file=sys.stderr)  # a failed fit stays failed: exit 3
        return EXIT_FAILED
    lines = [
        f"fit {s['status']}: objective {s['objective_before']:.6g} -> "
        f"{s['objective_after']:.6g} in {evaluations_text(s)}, {s['wall_time_s']:.1f} s"
    ]
    lines.append(res.errors.to_string(index=False, float_format=lambda v: f"{v:.4g}"))
    lines.append("parameters (value, 95 % interval, unit):")
    from .report.format import fmt_num, interval_text

    for name, p in s["parameters"].items():
        flag = ""
        if p.get("at_bound"):
            flag += "  [at a bound]"
        if p.get("determined") is False:
            flag += "  [not determined by the data]"
        iv = p.get("interval_95") or [None, None]
        if None in iv or len(iv) != 2:
            value, interval = fmt_num(p["value"], 6), "[–]"
        else:
            value, interval = interval_text(p["value"], iv[0], iv[1])
        unit = p.get("unit") or "-"
        lines.append(
            f"  {name:<20} {value:>10} {interval:<24} {unit:<6} (bounds "
            f"{p['bounds'][0]:.3g} .. {p['bounds'][1]:.3g}){flag}"
        )
    verdict = s.get("verdict") or {}
    if verdict:
        lines.append(f"verdict: {verdict['status']}" + (
            f" ({len(verdict['reasons'])} reason(s), printed above as warnings)"
            if verdict["reasons"] else ""))  # fmt: skip
    ident = s.get("identifiability") or {}
    if ident.get("warning"):
        print(f"tbmcal: warning: {ident['warning']}", file=sys.stderr)
    failed = s["status"] == "failed"
    cal = "" if failed else "calibrated.yaml, "  # (a failed fit has none)
    extra = "".join(f", {f}" for f in ("frf.csv", "mac.csv")
                    if res.run_dir is not None and (res.run_dir / f).exists())  # fmt: skip
    lines.append(f"wrote {res.run_dir}/{cal}errors.csv, errors.md, history.csv, signals.csv"
                 f"{extra}, fit.json")  # fmt: skip
    _emit(args, s, "\n".join(lines))
    return EXIT_OK if s["status"] == "ok" else EXIT_FAILED


def cmd_check(args) -> int:
    from .app.commands import check

    if args.expand:
        return _expand(args)
    s = check(args.config)
    lines = [
        f"config      {s.config}",
        f"model       {s.dofs} DOFs, {s.springs} springs ({s.nonlinear_springs} nonlinear), "
        f"{s.path} path",
        f"time        {s.steps} steps of {s.dt:g} s",
        f"loads       {', '.join(s.loads)}",
        "sensors     "
        + ", ".join(
            f"{x['name']}" + (f" <- {x['channel']}" if x["channel"] else "") for x in s.sensors
        ),
        "modes [Hz]  " + ", ".join(f"{f:.4g}" for f in s.first_frequencies_hz),
    ]
    if s.quality is not None:
        hidden = int(s.quality.attrs.get("not_shown", 0))
        more = f" ({hidden} other channel(s) of the file are not used)" if hidden else ""
        lines += ["", f"data quality of the channels the config uses{more}:",
                  s.quality.to_string()]  # fmt: skip
    lines.append("ok: the config and its data are valid")
    for w in s.warnings:  # one prefix for every command's warnings
        print(f"tbmcal: warning: {w}", file=sys.stderr)
    _emit(args, s.as_dict(), "\n".join(lines))
    return EXIT_OK


def _expand(args) -> int:
    from .config import dump_yaml, load_config
    from .exceptions import ConfigError, DataError
    from .model import templates

    cfg = load_config(args.config)
    spec = cfg.model_section()
    if "template" not in spec:
        explicit = spec
    else:
        try:
            explicit = templates.expand(spec["template"], spec.get("parameters") or {}, key="model")
        except (ConfigError, DataError) as exc:
            raise exc.located(file=cfg.file) from None
        explicit = {
            **explicit,
            **{k: v for k, v in spec.items() if k not in ("template", "parameters")},
        }
    print(dump_yaml({"model": explicit}), end="")
    return EXIT_OK


def cmd_report(args) -> int:
    from ._outdir import claim, mark
    from .report import render_report

    if args.out:  # (the report checks that RUN_DIR is a run directory)
        claim(args.out, key="--out", command="tbmcal report", create=False)
    res = render_report(args.run_dir, out=args.out, progress=None if not args.quiet else False)
    if args.out:
        mark(args.out, "tbmcal report")  # tbmcal's folder now: a second report may replace it
    for w in res.warnings:
        print(f"tbmcal: warning: {w}", file=sys.stderr)
    payload = {
        "status": res.status,
        "html": str(res.html),
        "markdown": str(res.markdown),
        "images": [str(i) for i in res.images],
        "warnings": list(res.warnings),
    }
    verdict = f", verdict {res.verdict}" if res.verdict else ""
    _emit(args, payload, f"wrote {res.html} and {res.markdown} (run status: {res.status}{verdict})")
    return EXIT_OK


def cmd_batch(args) -> int:
    from .app.batch import BatchInterrupted, run_batch

    try:
        res = run_batch(
            args.config,
            args.data_dir,
            out=args.out,
            pattern=args.pattern,
            workers=args.workers,
            scheduler=args.scheduler,
            resume=args.resume,
            force=args.force,
            seed=args.seed,
            max_evals=args.max_evals,
            progress=None if not args.quiet else False,
            watch=args.watch,
        )
    except BatchInterrupted as exc:
        print(f"tbmcal: {exc}", file=sys.stderr)
        return EXIT_FAILED
    text = res.text()
    if not args.no_report:
        from .report import render_report
        from .report.freshness import report_is_current

        if res.fitted or not report_is_current(res.out):
            page = render_report(res.out, progress=None if not args.quiet else False)
            text += f"\nwrote {page.html}"
        else:
            text += f"\n{res.out / 'report.html'} is up to date"
    _emit(args, res.to_dict(), text)
    if res.logs and res.exit_code == EXIT_OK and not any(lg.result == "ok" for lg in res.logs):
        # every log failed on its own data: nothing was calibrated, the input is wrong
        first = next(lg for lg in res.logs if lg.result == "failed")
        reason = " ".join(first.reason.split())
        print(
            f"tbmcal: error: {args.data_dir}: no log was calibrated: all {len(res.logs)} failed "
            f"(see {res.out / 'summary.csv'}); the first, {first.name}: {reason}",
            file=sys.stderr,
        )
        return EXIT_INPUT
    return res.exit_code


def cmd_sweep(args) -> int:
    from ._outdir import claim, mark
    from .app.sweep import sweep
    from .config import load_config

    if args.out:
        inputs = load_config(args.config).input_files()
        claim(args.out, key="--out", inputs=inputs, command="tbmcal sweep", create=False)
    res = sweep(
        args.config,
        args.param,
        args.values,
        params=args.params,
        draws=args.draws,
        out=args.out,
        progress=None if not args.quiet else False,
    )
    if args.out:
        mark(args.out, "tbmcal sweep")  # tbmcal's folder now: a second sweep may replace it
    text = res.text() + "\nwrote " + ", ".join(str(f) for f in res.files)
    if res.n_failed:
        text += f"\n{res.n_failed} of {len(res.values)} values failed (status in sweep.csv)"
    _emit(args, res.as_dict(), text)
    return EXIT_FAILED if res.n_failed == len(res.values) else EXIT_OK


COMMANDS = {
    "simulate": cmd_simulate,
    "modal": cmd_modal,
    "identify": cmd_identify,
    "check": cmd_check,
    "fit": cmd_fit,
    "report": cmd_report,
    "batch": cmd_batch,
    "sweep": cmd_sweep,
}

if __name__ == "__main__":
    sys.exit(main())
