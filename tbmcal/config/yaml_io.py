"""YAML reading and writing with YAML 1.2 numbers (``1.4e9`` is a float, not a string)."""

from __future__ import annotations

import re
from pathlib import Path
from typing import Any

import yaml

from ..exceptions import ConfigError


class _Loader(yaml.SafeLoader):
    pass


# YAML 1.1 (PyYAML) reads 1.4e9 or 3e8 as strings; accept them as floats as YAML 1.2 does.
_Loader.add_implicit_resolver(
    "tag:yaml.org,2002:float",
    re.compile(
        r"""^(?:[-+]?(?:[0-9][0-9_]*)\.[0-9_]*(?:[eE][-+]?[0-9]+)?
        |[-+]?(?:[0-9][0-9_]*)(?:[eE][-+]?[0-9]+)
        |\.[0-9_]+(?:[eE][-+]?[0-9]+)?
        |[-+]?\.(?:inf|Inf|INF)
        |\.(?:nan|NaN|NAN))$""",
        re.X,
    ),
    list("-+0123456789."),
)


class _Dumper(yaml.SafeDumper):
    pass


def _float(dumper: yaml.SafeDumper, value: float) -> yaml.ScalarNode:
    text = repr(float(value))
    if "e" in text and "." not in text.split("e")[0]:
        text = text.replace("e", ".0e")  # keep it a float for YAML 1.1 readers too
    return dumper.represent_scalar("tag:yaml.org,2002:float", text)


def _list(dumper: yaml.SafeDumper, value: list) -> yaml.SequenceNode:
    flow = all(isinstance(v, (int, float, str, bool)) or v is None for v in value)
    return dumper.represent_sequence("tag:yaml.org,2002:seq", value, flow_style=flow)


_Dumper.add_representer(float, _float)
_Dumper.add_representer(list, _list)


def load_yaml(path: str | Path) -> Any:
    """Parse a YAML file; a missing file or a syntax error is a ConfigError naming the file."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise ConfigError("file not found", file=str(path)) from None
    except (OSError, UnicodeDecodeError) as exc:
        raise ConfigError(f"cannot read the file: {exc}", file=str(path)) from None
    try:
        loader = _Loader(text)
        try:
            node = loader.get_single_node()
            if node is not None:
                _no_duplicates(node, "", path)
            return loader.construct_document(node) if node is not None else None
        finally:
            loader.dispose()
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f"line {mark.line + 1}, column {mark.column + 1}: " if mark else ""
        raise ConfigError(
            f"invalid YAML: {where}{getattr(exc, 'problem', exc)}", file=str(path)
        ) from None


def _no_duplicates(node: yaml.Node, key: str, path: Path) -> None:
    """ConfigError naming the key path and both lines when a mapping repeats a key (YAML says
    keys are unique; PyYAML would keep the last one silently)."""
    if isinstance(node, yaml.MappingNode):
        seen: dict[str, int] = {}
        for k, v in node.value:
            name = str(k.value) if isinstance(k, yaml.ScalarNode) else "?"
            where = f"{key}.{name}" if key else name
            line = k.start_mark.line + 1
            if isinstance(k, yaml.ScalarNode) and name in seen and name != "<<":
                raise ConfigError(
                    f"key '{name}' appears twice (lines {seen[name]} and {line}); expected each "
                    "key once: delete the one that is wrong",
                    key=where,
                    file=str(path),
                )
            seen[name] = line
            _no_duplicates(v, where, path)
    elif isinstance(node, yaml.SequenceNode):
        for i, v in enumerate(node.value):
            _no_duplicates(v, f"{key}[{i}]", path)


def dump_yaml(data: Any) -> str:
    """YAML text for plain data (dicts keep their order)."""
    return yaml.dump(data, Dumper=_Dumper, sort_keys=False, allow_unicode=True, width=100)
