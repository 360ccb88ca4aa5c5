"""The ``sensors`` entries and ``model.solver`` as typed specs, each read once from the config;
:func:`sensors_for` resolves the sensors' DOFs on the built model."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from .._spec import Kind, Rule, from_mapping, option
from ..data.units import check_unit
from ..exceptions import ConfigError
from ..model import Model
from ..model.build import model_gauge
from ..simulation import QUANTITIES, Sensor


@dataclass(frozen=True, kw_only=True)
class SolverSpec:
    """``model.solver``: the solution path and the highest mode kept (Hz; None: every mode)."""

    path: str = option("auto", ("auto", "modal", "dense"))
    max_mode_hz: float | None = option(None, Rule.POSITIVE)


def _model_ref(value: Any, key: str) -> Any:
    """A DOF reference as given; :func:`sensors_for` checks it against the model."""
    return value


def _acceleration_unit(value: Any, key: str) -> str:
    """The unit a sensor's log channel is in (its channels are accelerations)."""
    return check_unit(value, key, "acceleration")


@dataclass(frozen=True, kw_only=True)
class SensorSpec:
    """One ``sensors`` entry: a reading of ``dof`` or of a ``gauge`` {dof: coefficient},
    compared with the log's ``channel`` (in ``units``, times ``sign``) when it has one."""

    name: str = option(kind=Kind.STR)
    channel: str | None = option(None, Kind.STR)
    dof: Any = option(None, _model_ref)
    gauge: Mapping[str, Any] | None = option(None, Kind.MAP)
    quantity: str = option("acceleration", QUANTITIES)
    relative: bool = option(False, Kind.BOOL)
    units: str | None = option(None, _acceleration_unit)
    sign: float = option(1.0, Rule.FINITE)

    def validate(self, key: str) -> None:
        if (self.dof is None) == (self.gauge is None):
            raise ConfigError("give exactly one of dof or gauge", key=key)


def read_sensors(items: Any) -> tuple[SensorSpec, ...]:
    """The ``sensors`` list as specs; ConfigError naming ``sensors[i]...`` otherwise."""
    if items is None:
        raise ConfigError("no sensors: add at least one {name, dof} entry", key="sensors")
    if not isinstance(items, list) or not items:
        raise ConfigError("expected a non-empty list of sensors", key="sensors")
    specs: list[SensorSpec] = []
    for i, s in enumerate(items):
        spec = from_mapping(SensorSpec, s, f"sensors[{i}]")
        if any(p.name == spec.name for p in specs):
            raise ConfigError(f"duplicate sensor name '{spec.name}'", key=f"sensors[{i}].name")
        specs.append(spec)
    return tuple(specs)


def sensors_for(model: Model, specs: tuple[SensorSpec, ...]) -> list[Sensor]:
    """The sensors of ``specs`` on ``model`` (their DOFs checked: bodies, directions, not
    ground)."""
    sensors = []
    for i, s in enumerate(specs):
        key = f"sensors[{i}]"
        if s.dof is None and not s.gauge:
            raise ConfigError("expected a mapping {dof: coefficient}", key=f"{key}.gauge")
        gauge = model_gauge(model, s.dof, s.gauge, key)
        if "ground" in gauge:
            raise ConfigError("a sensor cannot read 'ground'", key=key)
        sensors.append(Sensor(s.name, gauge, s.quantity, s.relative))
    return sensors
