"""tbmcal: calibrate lumped-mass dynamics models of TBM main drives against vibration logs."""

from .exceptions import ConfigError, DataError, TbmcalError, TbmcalWarning

__version__ = "0.1.0"

__all__ = ["ConfigError", "DataError", "TbmcalError", "TbmcalWarning", "__version__"]
