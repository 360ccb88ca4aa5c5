"""Layer 7: the config file (schema, YAML), and the scenario it describes."""

from .problem import Scenario, build_scenario, conditions_of
from .schema import Config, config_from_dict, load_config
from .yaml_io import dump_yaml, load_yaml

__all__ = [
    "Config",
    "Scenario",
    "build_scenario",
    "conditions_of",
    "config_from_dict",
    "dump_yaml",
    "load_config",
    "load_yaml",
]
