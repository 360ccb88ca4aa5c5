"""Identification hygiene: forced lines, channels not aligned, close pairs of poles.

Synthetic logs from tests/identify/hygiene_cases.py (its own modal generator); the real
shake-table logs from the repository's measurements/ and, for the records the repository does
not ship (the sine and Northridge records), from the shared data folder beside the repository
(skipped, saying so, where it is absent).
"""

from __future__ import annotations

import copy
import json
import warnings
from types import SimpleNamespace

import numpy as np
import pytest
import yaml
from _helpers import CONFIGS, ROOT, run_cli
from hygiene_cases import MASSES, STIFF, close_pair, lagged, lightly_damped, sine_driven

from tbmcal.app.identify import identify
from tbmcal.calibration.metric_kinds.modal import condition_modes
from tbmcal.calibration.targets import MeasuredIO
from tbmcal.config.schema import config_from_dict
from tbmcal.data import modes as modes_module
from tbmcal.data.modes import identify_modes
from tbmcal.exceptions import FitWarning

F0 = 1.497  # the synthetic table's drive (Hz)
SENSORS = ("a1", "a2", "a3")
SHARED = ROOT.parent / "shared" / "data" / "real" / "berkeley_shake_table"


def _near(freqs, f, rtol) -> bool:
    return bool(np.any(np.abs(np.asarray(freqs, float) / f - 1.0) <= rtol))


def _lag_ms(note: str, sensor: str) -> float:
    """The lag (ms, positive: late) the alignment warning gives for ``sensor``."""
    ms, when = note.split(f"'{sensor}' ")[1].split(" ms ", 1)
    return float(ms) * (1.0 if when.startswith("late") else -1.0)


def _forced_hz(modes) -> list[float]:
    return [f["frequency_hz"] for f in modes.forced]


# -- forced lines --------------------------------------------------------------------------------
@pytest.mark.slow
@pytest.mark.parametrize("seed", [0, 1])
def test_output_only_sine_lines_are_forced_not_modes(seed):
    """No excitation channel: the drive's line and its harmonics (near-zero damping) are
    forced; the first mode (6.54 Hz) stays a mode and no mode sits on a harmonic."""
    log = sine_driven(seed=seed)
    modes = identify_modes(log.outputs, log.fs, sensors=SENSORS, fmax=30.0)
    forced = _forced_hz(modes)
    assert len(forced) >= 2, modes.forced
    for f in forced:  # every forced line is a harmonic of the drive
        k = round(f / F0)
        assert k >= 1 and abs(f / (k * F0) - 1.0) < 0.003, (f, modes.forced)
    assert _near(forced, 2 * F0, 0.003)
    for k in (1, 2, 3):
        assert not _near(modes.frequency_hz, k * F0, 0.01), (k, modes.frequency_hz)
    assert _near(modes.frequency_hz, log.frequencies_hz[0], 0.01), modes.frequency_hz
    assert all(f["damping_ratio"] < 0.002 for f in modes.forced)


def test_output_only_with_the_excitation_names_it():
    """A measured table channel, identification still output-only: the reasons cite the
    excitation's line and the coherence with it."""
    log = sine_driven(seed=1)
    modes = identify_modes(
        log.outputs, log.fs, sensors=SENSORS, excitation=log.excitation, fmax=30.0
    )
    assert modes.method == "ssi-cov"
    assert _near(_forced_hz(modes), F0, 0.003) and _near(_forced_hz(modes), 2 * F0, 0.003)
    for f in modes.forced:
        assert "excitation's" in f["reason"] and "coherence" in f["reason"], f
        assert set(f) == {"frequency_hz", "damping_ratio", "quality", "reason"}
    assert _near(modes.frequency_hz, log.frequencies_hz[0], 0.01)


def test_input_output_sine_record_keeps_the_modes():
    """Input-output the drive is an input, not a pole: the three modes, no forced line."""
    log = sine_driven(seed=1)
    modes = identify_modes(log.outputs, log.fs, sensors=SENSORS, inputs=log.excitation, fmax=30)
    assert modes.forced == ()
    assert len(modes) == 3
    assert np.allclose(modes.frequency_hz, log.frequencies_hz, rtol=0.005)


@pytest.mark.slow
def test_broadband_record_has_no_forced_line_and_no_warning():
    """The control: broadband base motion, channels aligned."""
    log = lagged((0.0, 0.0, 0.0))
    for inputs in (None, log.excitation):
        modes = identify_modes(
            log.outputs, log.fs, sensors=SENSORS, inputs=inputs, excitation=log.excitation,
            fmax=30.0,
        )  # fmt: skip
        assert modes.forced == () and modes.warnings == (), (modes.forced, modes.warnings)
    assert np.allclose(modes.frequency_hz, log.frequencies_hz, rtol=0.005)


@pytest.mark.slow
def test_lightly_damped_modes_are_not_forced_lines():
    """ζ = 0.1 %, no excitation channel: the poles have a line's damping and the strongest
    stands 30 dB above its floor, but their bands are random (kurtosis ≈ 3): modes."""
    log = lightly_damped()
    modes = identify_modes(log.outputs, log.fs, sensors=SENSORS, fmax=30.0)
    assert modes.forced == ()
    assert np.allclose(modes.frequency_hz, log.frequencies_hz, rtol=0.002)
    assert np.all(modes.damping_ratio < 0.002)


def test_condition_modes_leaves_forced_lines_out_and_warns():
    """The modal metric's identification: output-only with the measured table, the lines are
    out of the modes and a FitWarning names them."""
    log = sine_driven(seed=1)
    io = MeasuredIO(
        sensors=tuple(SimpleNamespace(name=s) for s in SENSORS),  # type: ignore[arg-type]
        y=log.outputs,
        inputs=(),
        u=log.excitation,
        fs=log.fs,
        band_hz=(0.5, 30.0),
    )
    with pytest.warns(FitWarning, match="forced lines, not modes: 1.497 Hz"):
        modes = condition_modes(io, output_only=True)
    assert _near(_forced_hz(modes), F0, 0.003)
    assert not _near(modes.frequency_hz, F0, 0.01)


# -- channels not aligned ------------------------------------------------------------------------
@pytest.mark.slow
def test_lagged_channels_are_named_and_realigned_input_output():
    """Sensors 7, 42 and 21 ms behind the base channel: unaligned no mode passes the cut-off;
    the warning names each lag (within 1 ms) and measurement.align, and the modes come back."""
    log = lagged((0.007, 0.042, 0.021))
    modes = identify_modes(log.outputs, log.fs, sensors=SENSORS, inputs=log.excitation, fmax=30)
    (note,) = modes.warnings
    assert "measurement.align" in note and "unaligned 0 mode(s)" in note, note
    for s, lag_ms in zip(SENSORS, (7, 42, 21), strict=True):
        assert abs(_lag_ms(note, s) - lag_ms) < 1.0, note
    assert len(modes) == 3
    assert np.allclose(modes.frequency_hz, log.frequencies_hz, rtol=0.005)


def test_lagged_channels_output_only():
    """Output-only with no excitation channel: the lags are relative to the first sensor."""
    log = lagged((0.007, 0.042, 0.021))
    modes = identify_modes(log.outputs, log.fs, sensors=SENSORS, fmax=30.0)
    (note,) = modes.warnings
    assert "not aligned with 'a1'" in note and "measurement.align" in note, note
    assert abs(_lag_ms(note, "a2") - 35.0) < 2.0, note
    assert _near(modes.frequency_hz, log.frequencies_hz[0], 0.01), modes.frequency_hz


def _three_story(record: str | None = None, *, align: bool = True, segment=None):
    data = copy.deepcopy(yaml.safe_load((CONFIGS / "berkeley_three_story.yaml").read_text()))
    m = data["measurement"]
    if record is not None:
        files = {"table": "Ground", "f1": "1st", "f2": "2nd", "f3": "3rd"}
        m["file"] = {p: str(SHARED / f"Stiff_3_story__{record}__{f}_Floor.csv")
                     for p, f in files.items()}  # fmt: skip
    if not align:
        del m["align"]
    if segment:
        m["segment"] = segment
    return config_from_dict(data, base_dir=CONFIGS)


def _one_story(record: str):
    data = copy.deepcopy(yaml.safe_load((CONFIGS / "berkeley_one_story.yaml").read_text()))
    data["measurement"]["file"] = {
        p: str(SHARED / f"Stiff_1_story__{record}__{f}_Floor.csv")
        for p, f in {"table": "Ground", "top": "Top"}.items()
    }
    data["measurement"]["segment"] = {"start_s": 2.0, "duration_s": 20.0}
    return config_from_dict(data, base_dir=CONFIGS)


@pytest.mark.slow
def test_real_three_story_without_align_warns_and_finds_the_modes():
    """The repository's Bonus Event logs without measurement.align: output-only no mode passes
    the cut-off unaligned; the warning names the clock offsets the config's align removes
    (7, 34, 12 ms) and the modes match the aligned config's within 0.5 %."""
    aligned = identify(_three_story(), output_only=True, write=False)
    modes = identify(_three_story(align=False), output_only=True, write=False)
    (note,) = modes.warnings
    assert "measurement.align" in note and "unaligned 0 mode(s)" in note, note
    for s, lag_ms in (("floor1_x", 7.0), ("floor2_x", 34.0), ("roof_x", 12.0)):
        assert abs(_lag_ms(note, s) - lag_ms) < 2.0, note
    assert aligned.warnings == () and len(aligned) == len(modes) == 4
    assert np.allclose(modes.frequency_hz, aligned.frequency_hz, rtol=0.005)


# -- close pairs ---------------------------------------------------------------------------------
@pytest.mark.slow
def test_close_pair_with_different_shapes_is_kept_and_named():
    """Modes at 7.71 and 7.84 Hz (1.7 % apart), shapes orthogonal at the sensors."""
    log = close_pair()
    modes = identify_modes(log.outputs, log.fs, sensors=SENSORS, fmax=30.0)
    assert _near(modes.frequency_hz, 7.71, 0.005) and _near(modes.frequency_hz, 7.84, 0.005)
    assert any("close pair" in w and "both kept" in w for w in modes.warnings), modes.warnings


def test_close_pair_with_one_shape_keeps_one_and_says_so():
    """Two candidates 1.7 % apart whose shapes agree at the sensors: the better one is kept,
    and a warning says which and why (the duplicate rule no longer acts in silence)."""
    shape = np.array([1.0, 0.8, 0.5], complex)
    cands = [(7.71, 0.01, shape, 0.9), (7.84, 0.01, shape * 1.1, 0.7), (16.0, 0.01, shape, 1.0)]
    kept, notes = modes_module._distinct(cands)
    assert [m[0] for m in kept] == [7.71, 16.0]
    (note,) = notes
    assert "7.71 Hz (quality 0.90) and 7.84 Hz" in note and "kept 7.71 Hz only" in note, note


# -- the command line ----------------------------------------------------------------------------
def _sine_config(tmp_path) -> str:
    log = sine_driven(seed=1)
    n = log.outputs.shape[1]
    cols = np.column_stack([np.arange(n) / log.fs, log.excitation[0], *log.outputs])
    path = tmp_path / "sine.csv"
    np.savetxt(path, cols, delimiter=",", header="time_s,table,A1,A2,A3", comments="")
    names = ("f1", "f2", "f3")
    ends = ["ground", *(f"{b}.x" for b in names)]
    cfg = {
        "name": "sine-table",
        "model": {
            "bodies": [
                {"name": b, "mass": m, "dofs": ["x"]} for b, m in zip(names, MASSES, strict=True)
            ],
            "springs": [
                {"name": f"k{i + 1}", "between": [ends[i + 1], ends[i]], "k": k}
                for i, k in enumerate(STIFF)
            ],
            "damping": {"modal_zeta": 0.02},
            "dt": 1e-3,
        },
        "excitation": [{"base": "x", "channel": "table"}],
        "measurement": {
            "file": str(path),
            "time_column": "time_s",
            "units": "m/s2",
            "filter": {"highpass_hz": 0.5, "lowpass_hz": 30.0},
        },
        "sensors": [
            {"name": s, "channel": f"A{i + 1}", "dof": f"{names[i]}.x"}
            for i, s in enumerate(SENSORS)
        ],
        "targets": {"metric": "modal"},
    }
    out = tmp_path / "sine.yaml"
    out.write_text(yaml.safe_dump(cfg))
    return str(out)


@pytest.mark.slow
def test_cli_lists_forced_lines_in_csv_json_and_text(tmp_path):
    cfg = _sine_config(tmp_path)
    r = run_cli("identify", cfg, "--output-only", "--json", "--out", tmp_path / "out")
    assert r.returncode == 0, r.stderr
    out = json.loads(r.stdout)
    assert set(out) == {"method", "modes", "forced", "warnings"}
    assert _near([f["frequency_hz"] for f in out["forced"]], F0, 0.003)
    assert set(out["modes"][0]) == {"index", "frequency_hz", "damping_ratio", "shape", "quality"}
    lines = (tmp_path / "out" / "measured_modes.csv").read_text().splitlines()
    assert lines[0].startswith("index,kind,frequency_hz,")
    kinds = [row.split(",")[1] for row in lines[1:]]
    assert kinds.count("forced") == len(out["forced"]) and kinds.count("mode") == len(out["modes"])
    text = run_cli("identify", cfg, "--output-only", "--out", tmp_path / "out")
    assert text.returncode == 0, text.stderr
    assert "forced" in text.stdout and "excitation's dominant line" in text.stdout


@pytest.mark.slow
def test_cli_warns_of_channels_not_aligned(tmp_path):
    data = copy.deepcopy(yaml.safe_load((CONFIGS / "berkeley_three_story.yaml").read_text()))
    del data["measurement"]["align"]
    data["measurement"]["file"] = {
        p: str((CONFIGS / f).resolve()) for p, f in data["measurement"]["file"].items()
    }
    cfg = tmp_path / "unaligned.yaml"
    cfg.write_text(yaml.safe_dump(data))
    r = run_cli("identify", cfg, "--output-only", "--json", "--out", tmp_path / "out")
    assert r.returncode == 0, r.stderr
    assert "tbmcal: warning: channels are not aligned with the excitation: 'floor1_x' " in r.stderr
    assert any("measurement.align" in w for w in json.loads(r.stdout)["warnings"])


# -- the real sine and Northridge records --------------------------------------------------------
needs_shared = pytest.mark.skipif(
    not SHARED.is_dir(),
    reason="the shake-table sine and Northridge records are not in the repository: they are "
    "read from the shared data folder beside it (shared/data/real/berkeley_shake_table), "
    "absent here",
)


@needs_shared
@pytest.mark.slow
@pytest.mark.parametrize("output_only", [True, False])
def test_real_three_story_sine_harmonic_is_forced(output_only):
    """Stiff 3-story, table driven at 0.998 Hz: its 40th harmonic (39.9 Hz, beside the 38.9 Hz
    mode) came out as the best mode (quality 0.99, ζ 0.02 %); now it is forced."""
    cfg = _three_story("Sine_1.0", segment={"start_s": 2.0, "duration_s": 45.0})
    modes = identify(cfg, output_only=output_only, write=False)
    (line,) = [f for f in modes.forced if abs(f["frequency_hz"] - 39.9) < 0.05]
    assert "harmonic 40 of the excitation's line" in line["reason"], line
    assert not _near(modes.frequency_hz, 39.9, 0.005)
    assert _near(modes.frequency_hz, 25.3, 0.015), modes.frequency_hz


@needs_shared
@pytest.mark.parametrize("trial", [1, 2])
def test_real_one_story_sine_drive_is_forced(trial):
    """Stiff 1-story, 2 Hz sine: the drive's line is forced in both trials. Trial 1 keeps the
    21.95 Hz mode (its own damping, 0.5 %); in trial 2 the 11th harmonic sits on it and the
    pole has a line's damping (0.07 %): forced, as the reason says."""
    modes = identify(_one_story(f"Sine_Wave_Trial_{trial}_2cm_2Hz"), output_only=True, write=False)
    assert _near(_forced_hz(modes), 2.0, 0.003), modes.forced
    if trial == 1:
        assert _near(modes.frequency_hz, 21.95, 0.003), modes.frequency_hz
    else:
        (hidden,) = [f for f in modes.forced if abs(f["frequency_hz"] - 21.95) < 0.05]
        assert hidden["reason"].startswith("harmonic 11 of the excitation's line")


@needs_shared
@pytest.mark.slow
def test_real_close_pair_is_reported():
    """Stiff 3-story, Northridge, input-output: poles at 7.71 and 7.84 Hz with one shape at the
    three sensors; one is kept and the warning says so."""
    cfg = _three_story("Northridge", segment={"start_s": 2.0, "duration_s": 100.0})
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        modes = identify(cfg, write=False)
    (note,) = [w for w in modes.warnings if w.startswith("close pair")]
    assert "7.835 Hz" in note and "7.706 Hz" in note and "kept 7.835 Hz only" in note, note
    assert _near(modes.frequency_hz, 7.835, 0.002)
