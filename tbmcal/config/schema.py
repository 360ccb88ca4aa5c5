"""The config file: top-level keys, loading, paths, the run directory."""

from __future__ import annotations

import hashlib
import os
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from .._spec import from_mapping, option, parse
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

    dir: str | None = option(None, "str")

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


@dataclass(frozen=True)
class Config:
    """A loaded config: the raw mapping, where it came from and its sha256."""

    data: Mapping[str, Any]
    path: Path | None = None
    sha256: str = ""

    @property
    def name(self) -> str:
        return str(self.data.get("name") or (self.path.stem if self.path else "run"))

    @property
    def output(self) -> OutputSpec:
        return from_mapping(OutputSpec, self.data.get("output"), "output")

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

    def run_dir(self, out: str | None = None) -> Path:
        """--out (relative to the working directory), else output.dir (relative to the
        config's folder), else reports/<name>/ (relative to the working directory).

        ConfigError (naming ``--out`` or ``output.dir``) when the directory cannot be made:
        the path or one of its parents is a file, or the nearest existing folder is not
        writable."""
        if out:
            return check_out_dir(out, "--out")
        if self.output.dir:
            d = Path(self.output.dir)
            return check_out_dir(d if d.is_absolute() else self.base_dir / d, "output.dir",
                                 file=self.file)  # fmt: skip
        return check_out_dir(Path("reports") / self.name, "name", file=self.file)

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
    return parse(value, "seed", key)


def check_top_values(data: Mapping[str, Any]) -> None:
    """``name`` (a plain name: it becomes the folder reports/<name>/), ``output.dir`` (inside
    the config's folder, or absolute) and ``calibrate.seed``."""
    if "name" in data:
        name = as_str(data["name"], "name")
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
