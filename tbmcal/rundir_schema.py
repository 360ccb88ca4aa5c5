"""The files of a run directory, described once: their names, fit.json's keys, the columns of
history.csv and errors.csv.

The writers (``fitting``, ``fit_outputs``, ``calibration.evaluations``) and the readers
(``report``, ``batch``) take the names from here. No tbmcal imports: any layer may import it.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence
from typing import Any, NotRequired, TypedDict

FIT_JSON = "fit.json"
ERRORS_CSV = "errors.csv"
ERRORS_MD = "errors.md"
HISTORY_CSV = "history.csv"
HISTORY_RESIDUALS = "history_residuals.bin"
SIGNALS_CSV = "signals.csv"
#: the report's modal figures: measured vs model FRF, MAC of measured vs model modes
FRF_CSV = "frf.csv"
MAC_CSV = "mac.csv"
CALIBRATED_YAML = "calibrated.yaml"
OPTIMIZER_STATE = "optimizer_state.json"
STUDY_DB = "study.db"
MCMC_STATE = "mcmc_state.npz"

#: the files a finished fit writes (fit.json first: it says what the run is)
RUN_FILES = (FIT_JSON, ERRORS_CSV, HISTORY_CSV, SIGNALS_CSV, CALIBRATED_YAML)
REPORT_FILES = ("report.html", "report.md")
#: what a fresh (not resumed) fit removes first, fit.json before history.csv: a kill in
#: between never leaves one run's fit.json with another run's history; then the earlier run's
#: other outputs (its report and calibrated values must not stand beside the new fit)
RESET_FILES = (FIT_JSON, HISTORY_CSV, HISTORY_RESIDUALS, CALIBRATED_YAML, ERRORS_CSV, ERRORS_MD,
               SIGNALS_CSV, FRF_CSV, MAC_CSV, *REPORT_FILES)  # fmt: skip
#: the tables of a batch directory
SUMMARY_CSV = "summary.csv"
DRIFT_CSV = "drift.csv"
BATCH_FILES = (SUMMARY_CSV, DRIFT_CSV)

# -- history.csv: one row per evaluation ----------------------------------------------------
#: index, batch, stage, <each calibrated parameter (physical value)>, objective, status, best,
#: elapsed_s (s since the run started), unit.<each free parameter>, residuals. Every stage of
#: the search writes its rows: ``stage`` is the target's phase (``screen``, ``local[0]``, ...)
#: or, for a smooth stand-in of the staged strategy, ``<stand-in>:<phase>`` (``frf:screen``),
#: whose ``objective`` is the stand-in's, not the target's
HISTORY_FIXED = (
    "index", "batch", "stage", "objective", "status", "best", "elapsed_s", "residuals",
)  # fmt: skip
#: prefix of the unit-cube coordinate columns (what resume reads back)
UNIT_PREFIX = "unit."
#: separates a stand-in's name from its phase in history.csv's ``stage``
STAND_IN_SEP = ":"


def stand_in_of(stage: object) -> str | None:
    """The stand-in a history.csv ``stage`` belongs to (``frf:screen`` -> ``frf``), None for a
    stage of the target."""
    text = "" if stage is None else str(stage)
    if STAND_IN_SEP not in text or text == "nan":
        return None
    return text.split(STAND_IN_SEP, 1)[0]


def stage_group(stage: object) -> str:
    """What a stage is drawn as: its stand-in's name, or ``target``."""
    return stand_in_of(stage) or "target"


def history_columns(names: Sequence[str], free_names: Sequence[str]) -> list[str]:
    """history.csv's header for calibrated parameters ``names`` (of which ``free_names`` are
    free)."""
    return [
        "index", "batch", "stage", *names, "objective", "status", "best", "elapsed_s",
        *(UNIT_PREFIX + n for n in free_names), "residuals",
    ]  # fmt: skip


def history_parameters(columns: Iterable[str]) -> list[str]:
    """The calibrated parameter columns of a history.csv header, in file order."""
    return [c for c in columns if c not in HISTORY_FIXED and not c.startswith(UNIT_PREFIX)]


# -- errors.csv: one row per compared quantity -------------------------------------------------
#: always there, in this order; ``band`` (psd_bands) or ``feature`` (rainflow) follows
#: ``sensor``, and metric modal appends ``mac_before``, ``mac_after``
ERRORS_COLUMNS = (
    "sensor", "measured", "simulated_before", "simulated_after", "error_before_pct",
    "error_after_pct", "units",
)  # fmt: skip
ERRORS_MODAL = ("mac_before", "mac_after")


def errors_columns(feature_column: str | None = None, modal: bool = False) -> list[str]:
    """errors.csv's columns: ERRORS_COLUMNS with a metric's feature column after ``sensor``
    and the modal metric's MAC columns last."""
    cols = list(ERRORS_COLUMNS)
    if feature_column:
        cols.insert(1, feature_column)
    return cols + list(ERRORS_MODAL) if modal else cols


# -- fit.json ----------------------------------------------------------------------------------
class ParameterRecord(TypedDict):
    """fit.json ``parameters.NAME`` (SI values)."""

    value: float
    unit: NotRequired[str]  # the unit the config gives it in (N/m, kg, kN, "-")
    initial: float
    bounds: list[float]  # [lo, hi]
    scale: str  # linear | log
    fixed: bool
    drives: list[str]
    #: from the identifiability analysis (absent when it did not run: a failed fit)
    at_bound: NotRequired[bool]
    determined: NotRequired[bool]
    #: from the uncertainty analysis: 95 % interval [lo, hi] (None: not finite), std
    interval_95: NotRequired[list[float | None]]
    std: NotRequired[float | None]
    one_sided: NotRequired[str]  # lower | upper: the interval reaches that bound
    undetermined: NotRequired[bool]  # the data do not determine it: interval = bounds


class MeasurementRecord(TypedDict):
    """fit.json ``measurement[i]``: one log the fit compared against."""

    file: str
    sha256: str
    sample_rate_hz: float
    segment_s: list[float]  # [start, end]


class ModelRecord(TypedDict):
    """fit.json ``model``."""

    template: str | None
    dofs: int
    dt: float  # s
    integrator: dict[str, Any]


class FitState(TypedDict):
    """fit.json while a fit runs (written before the first evaluation)."""

    config_sha256: str
    seed: int
    measurement_sha256: list[str]
    started_utc: str
    status: str  # running
    tbmcal_version: str
    resumed_utc: NotRequired[str]


class FitRecord(TypedDict):
    """fit.json of a finished (or interrupted) fit, key by key in file order."""

    status: str  # ok | failed | interrupted
    message: str
    success: bool
    objective_before: float
    objective_after: float
    metric: str
    error: str
    units: str
    parameters: dict[str, ParameterRecord]
    errors: list[dict[str, Any]]  # errors.csv's rows
    optimizer: dict[str, Any]  # the settings that rebuild the optimizer
    seed: int
    nfev: int  # the target's evaluations (history.csv's rows)
    nfev_total: int  # every stage's: the target's and the smooth stand-ins' (max_evals bounds it)
    nfev_stand_ins: dict[str, int]  # the staged strategy's stand-ins (frf, modal): their own
    nit: int
    evaluations_this_run: int
    wall_time_s: float
    started_utc: str
    finished_utc: str
    tbmcal_version: str
    config: str | None
    config_sha256: str
    measurement: list[MeasurementRecord]
    model: ModelRecord
    identifiability: dict[str, Any] | None
    uncertainty: dict[str, Any] | None
    phases: list[dict[str, Any]]
    verdict: dict[str, Any]
    natural_frequencies_hz: list[float]
    ok: bool


#: fit.json's keys, in file order
FIT_KEYS = tuple(FitRecord.__annotations__)


def evaluations_text(fit: Mapping[str, Any]) -> str:
    """fit.json's evaluation count as the summary line and the report say it: every stage's,
    with the staged strategy's stand-ins and the target's apart ("3812 evaluations (frf 1890,
    modal 1892, target 30)")."""
    n = int(fit["nfev"])
    parts = {k: int(v) for k, v in (fit.get("nfev_stand_ins") or {}).items()}
    total = int(fit.get("nfev_total") or n + sum(parts.values()))
    if not parts:
        return f"{total} evaluations"
    inner = ", ".join(f"{k} {v}" for k, v in [*parts.items(), ("target", n)])
    return f"{total} evaluations ({inner})"
