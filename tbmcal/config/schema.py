"""The config file: top-level keys, loading, paths, the run directory."""

from __future__ import annotations

import hashlib
import os
from collections.abc import Callable, Mapping
from dataclasses import dataclass, fields
from functools import cached_property
from pathlib import Path
from typing import Any, TypeVar

from .._spec import Kind, from_mapping, option, parse
from .._validate import as_str, check_keys
from ..exceptions import ConfigError, DataError
from .yaml_io import load_yaml

TOP_KEYS = (
    "name",
    "model",
    "excitation",
    "measurement",
    "sensors",
    "targets",
    "calibrate",
    "output",
    "calibration",
    "batch",
)


@dataclass(frozen=True, kw_only=True)
class OutputSpec:
    """``output``: ``dir``, the run directory (relative: to the config's folder, inside it)."""

    dir: str | None = option(None, Kind.STR)

    def validate(self, key: str) -> None:
        d = self.dir
        if (
            d is not None
            and not Path(d).is_absolute()
            and os.path.normpath(d).split(os.sep)[0] == ".."
        ):
            raise ConfigError(
                f"{d!r} leaves the config's folder (a relative output.dir is taken from the "
                "config's folder); give a folder inside it, an absolute path, or --out",
                key=f"{key}.dir",
            )


T = TypeVar("T")
_PARSED = "_parsed"  # the sections read by Config.parsed, kept in the instance's __dict__


@dataclass(frozen=True)
class Config:
    """A loaded config: the raw mapping, where it came from and its sha256.

    ``data`` is the file as given; a section's typed form is read from it once
    (:meth:`parsed`, :attr:`output`) and kept, so treat ``data`` as read-only (a changed config
    is a new one: :meth:`with_data`)."""

    data: Mapping[str, Any]
    path: Path | None = None
    sha256: str = ""

    def __getstate__(self) -> dict[str, Any]:
        return {f.name: getattr(self, f.name) for f in fields(self)}  # not the parsed sections

    def given(self, section: str) -> bool:
        """Whether the top-level ``section`` is given (present and not null)."""
        return self.data.get(section) is not None

    def parsed(self, section: str, read: Callable[[Any], T]) -> T:
        """``read(the section as given, None when absent)``: the section's typed form, read
        once for this config and kept by (``section``, ``read``), so give a module-level
        ``read`` (it raises ConfigError naming the key path)."""
        memo = self.__dict__.setdefault(_PARSED, {})
        if (section, read) not in memo:
            memo[section, read] = read(self.data.get(section))
        return memo[section, read]

    @property
    def name(self) -> str:
        return str(self.data.get("name") or (self.path.stem if self.path else "run"))

    @cached_property
    def output(self) -> OutputSpec:
        """The ``output`` section (read once)."""
        return from_mapping(OutputSpec, self.data.get("output"), "output")

    def model_section(self) -> dict[str, Any]:
        """A fresh copy of the ``model`` section as given (``{}`` when null): what build_model
        and the templates read (they check it)."""
        return dict(self.data["model"] or {})

    @cached_property
    def excitation_entries(self) -> tuple[Mapping[str, Any], ...]:
        """The top-level ``excitation`` entries that are mappings (none when absent or not a
        list; read_excitation checks them)."""
        entries = self.data.get("excitation") or []
        return (
            tuple(e for e in entries if isinstance(e, Mapping)) if isinstance(entries, list) else ()
        )

    @cached_property
    def measurement_mapping(self) -> Mapping[str, Any] | None:
        """The ``measurement`` section when it is one mapping (None: absent, a list of
        operating conditions, or not a mapping)."""
        m = self.data.get("measurement")
        return m if isinstance(m, Mapping) else None

    def conditions(self) -> list[Config]:
        """One config per operating condition: ``measurement`` may be a list of entries, each
        with its own ``excitation`` (default: the top-level one)."""
        m = self.data.get("measurement")
        if not isinstance(m, list):
            return [self]
        if not m:
            raise ConfigError(
                "expected at least one measurement", key="measurement", file=self.file
            )
        out = []
        for i, item in enumerate(m):
            if not isinstance(item, Mapping):
                raise ConfigError("expected a mapping", key=f"measurement[{i}]", file=self.file)
            item = dict(item)
            data = dict(self.data)
            data["excitation"] = item.pop("excitation", self.data.get("excitation"))
            data["measurement"] = item
            out.append(self.with_data(data))
        return out

    @cached_property
    def measurements(self) -> tuple[Mapping[str, Any], ...]:
        """The ``measurement`` entries that are mappings: the one given, or those of its list
        (none when absent; the entries are checked where they are read)."""
        ms = self.data.get("measurement")
        entries = ms if isinstance(ms, list) else [ms] if ms else []
        return tuple(m for m in entries if isinstance(m, Mapping))

    @property
    def base_dir(self) -> Path:
        return self.path.parent if self.path else Path.cwd()

    @property
    def file(self) -> str | None:
        return str(self.path) if self.path else None

    def resolve(self, value: Any, key: str) -> Path:
        """A file path from the config: absolute; else relative to the config's folder, or
        failing that to the working directory. A missing file names both places tried."""
        p = Path(as_str(value, key))
        if p.is_absolute():
            candidates = [p]
        else:
            candidates = [self.base_dir / p, Path.cwd() / p]
        for c in candidates:
            if c.exists():
                return c
        tried = " or ".join(str(c) for c in dict.fromkeys(candidates))
        raise ConfigError(f"file not found: {value} (looked for {tried})", key=key, file=self.file)

    def run_dir(self, out: str | None = None, *, claim: bool = True) -> Path:
        """--out (relative to the working directory), else output.dir (relative to the
        config's folder), else reports/<name>/ (relative to the working directory).

        ConfigError (naming ``--out``, ``output.dir`` or ``name``) when the directory cannot be
        made: the path or one of its parents is a file, or the nearest existing folder is not
        writable; with ``claim`` (see tbmcal._outdir) also when it holds files tbmcal did not
        write or the config or one of its data files; claim=False only checks the path (the
        caller claims it before writing).
        """
        if out:
            key, file, d = "--out", None, check_out_dir(out, "--out")
        elif self.output.dir:
            key, file, d = "output.dir", self.file, Path(self.output.dir)
            d = check_out_dir(self.base_dir / d, key, file=file)
            self._inside_base(d)
        else:
            key, file = "name", self.file
            d = check_out_dir(Path("reports") / self.name, key, file=file)
        if claim:  # (a fit claims its run directory itself, with what it writes)
            from .._outdir import FIT_OUTPUTS, OUTPUTS

            self.claim(d, out, writes=OUTPUTS - FIT_OUTPUTS)
        return d

    def _inside_base(self, d: Path) -> None:
        """A relative output.dir stays inside the config's folder, symbolic links followed."""
        if Path(str(self.output.dir)).is_absolute():
            return
        base, real = self.base_dir.resolve(), d.resolve()
        if real != base and base not in real.parents:
            raise ConfigError(
                f"{self.output.dir!r} leads out of the config's folder {base} to {real} through "
                "a symbolic link (a relative output.dir stays inside the config's folder); "
                "give an absolute path, or --out",
                key="output.dir",
                file=self.file,
            )

    def claim(self, d: Path, out: str | None = None, writes=None) -> Path:
        """Claim the run directory ``d`` (from ``out``, see run_dir) for the outputs (see
        tbmcal._outdir.claim), this config's files as the inputs; writes: the file names the
        command writes there (default: every name tbmcal writes)."""
        from .._outdir import OUTPUTS, claim

        key = "--out" if out else ("output.dir" if self.output.dir else "name")
        return claim(d, key=key, file=None if out else self.file, inputs=self.input_files(),
                     writes=OUTPUTS if writes is None else writes)  # fmt: skip

    def input_files(self) -> list[Path]:
        """The config file and the data files it names (those that exist)."""
        path = Path(self.path) if self.path else None  # (a caller may give a str)
        files = [path] if path is not None and path.exists() else []
        refs: list[tuple[Any, str]] = []
        for i, e in enumerate(self.data.get("excitation") or []):
            if isinstance(e, Mapping) and "file" in e:
                refs.append((e["file"], f"excitation[{i}].file"))
        for m in self.measurements:
            f = m.get("file")
            if isinstance(f, Mapping):
                refs += [(v, "measurement.file") for v in f.values()]
            elif f is not None:
                refs.append((f, "measurement.file"))
            for e in m.get("excitation") or []:
                if isinstance(e, Mapping) and "file" in e:
                    refs.append((e["file"], "measurement.excitation.file"))
        for value, key in refs:
            try:
                files.append(self.resolve(value, key))
            except (ConfigError, TypeError):
                continue
        return files

    def with_data(self, data: Mapping[str, Any]) -> Config:
        return Config(data, self.path, self.sha256)

    @classmethod
    def from_dict(cls, data: Mapping[str, Any], base_dir: str | Path | None = None) -> Config:
        """See :func:`config_from_dict`."""
        return config_from_dict(data, base_dir)


def load_config(path: str | Path) -> Config:
    """Read and check the top level of a config file (sections are checked where used)."""
    path = Path(path)
    data = load_yaml(path)
    if not isinstance(data, Mapping):
        raise ConfigError(
            f"expected a mapping at the top level, found {type(data).__name__}", file=str(path)
        )
    try:
        check_keys(data, "", TOP_KEYS, required=("model",))
        check_top_values(data)
    except (ConfigError, DataError) as exc:
        raise exc.located(file=str(path)) from None
    return Config(data, path, hashlib.sha256(path.read_bytes()).hexdigest())


def config_from_dict(data: Mapping[str, Any], base_dir: str | Path | None = None) -> Config:
    """A Config from an in-memory mapping (paths relative to ``base_dir`` or the cwd)."""
    check_keys(data, "", TOP_KEYS, required=("model",))
    check_top_values(data)
    path = Path(base_dir) / "<memory>.yaml" if base_dir else None
    return Config(data, path, "")


def check_seed(value: Any, key: str) -> int:
    """A seed: an integer 0 .. 2**32 - 1 (ConfigError naming ``key`` otherwise)."""
    return parse(value, Kind.SEED, key)


def check_top_values(data: Mapping[str, Any]) -> None:
    """``name`` (a plain name: it becomes the folder reports/<name>/), ``output.dir`` (inside
    the config's folder, or absolute) and ``calibrate.seed``."""
    if "name" in data:
        name = as_str(data["name"], "name")
        if any(ord(c) < 32 or ord(c) == 127 for c in name):
            raise ConfigError(
                f"expected a plain name on one line, found {name[:40]!r}: a line break or "
                "control character would break the folder name and the printed output",
                key="name",
            )
        if name.strip() in (".", "..") or any(c in name for c in "/\\\0"):
            raise ConfigError(
                f"expected a plain name (it becomes the folder reports/<name>/), found {name!r}; "
                "to write elsewhere use output.dir or --out",
                key="name",
            )
    from_mapping(OutputSpec, data.get("output"), "output")
    cal = data.get("calibrate")
    if isinstance(cal, Mapping) and cal.get("seed") is not None:
        check_seed(cal["seed"], "calibrate.seed")


def check_out_dir(path: str | Path, key: str, file: str | None = None) -> Path:
    """``path`` as an output directory that can be created and written; ConfigError naming
    ``key`` (and the config ``file``) when it is a file, lies under a file or is read-only."""
    p = Path(path)
    if p.exists() and not p.is_dir():
        raise ConfigError(
            f"{p}: expected a directory to write into, found a file", key=key, file=file
        )
    parent = p
    while not parent.exists() and parent != parent.parent:
        parent = parent.parent
    if parent.exists() and not parent.is_dir():
        raise ConfigError(
            f"{p}: cannot create the directory: {parent} is a file", key=key, file=file
        )
    if parent.exists() and not os.access(parent, os.W_OK | os.X_OK):
        raise ConfigError(f"{p}: cannot write there: {parent} is not writable", key=key, file=file)
    return p
