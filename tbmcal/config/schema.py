"""The config file: top-level keys, loading, paths, the run directory."""

from __future__ import annotations

import hashlib
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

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
        """--out, else output.dir, else reports/<name>/ (relative to the working directory)."""
        if out:
            return Path(out)
        o = self.data.get("output") or {}
        if o.get("dir"):
            return Path(o["dir"])
        return Path("reports") / self.name

    def with_data(self, data: Mapping[str, Any]) -> Config:
        return Config(data, self.path, self.sha256)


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
        if "name" in data:
            as_str(data["name"], "name")
        check_keys(data.get("output") or {}, "output", ("dir",))
    except (ConfigError, DataError) as exc:
        raise exc.located(file=str(path)) from None
    return Config(data, path, hashlib.sha256(path.read_bytes()).hexdigest())


def config_from_dict(data: Mapping[str, Any], base_dir: str | Path | None = None) -> Config:
    """A Config from an in-memory mapping (paths relative to ``base_dir`` or the cwd)."""
    check_keys(data, "", TOP_KEYS, required=("model",))
    path = Path(base_dir) / "<memory>.yaml" if base_dir else None
    return Config(data, path, "")
