"""Layer 7: the config file (schema, YAML); the scenario it describes is assembled in
:mod:`tbmcal.app.scenario`."""

from .schema import Config, config_from_dict, load_config
from .yaml_io import dump_yaml, load_yaml

__all__ = [
    "Config",
    "config_from_dict",
    "dump_yaml",
    "load_config",
    "load_yaml",
]
