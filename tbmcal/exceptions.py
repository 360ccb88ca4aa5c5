"""Errors and warnings raised by tbmcal.

Every error about user input names where the problem is: the file (when known), the key path
in the config (``model.springs[2].k``) or the column, what was expected and what was found.
"""

from __future__ import annotations


class TbmcalError(Exception):
    """Base class of every tbmcal error."""


class _LocatedError(TbmcalError, ValueError):
    """An input error that knows its file and key path.

    ``str(err)`` is ``"<file>: <key>: <message>"`` with the parts that are known.
    """

    def __init__(self, message: str, *, key: str | None = None, file: str | None = None):
        self.message = message
        self.key = key
        self.file = file
        super().__init__(self._compose())

    def _compose(self) -> str:
        parts = [p for p in (self.file, self.key) if p]
        return ": ".join([*parts, self.message])

    def __str__(self) -> str:
        return self._compose()

    def located(self, *, file: str | None = None, prefix: str | None = None):
        """Return the same error with a file and/or a key prefix filled in."""
        key = self.key
        if prefix:
            key = f"{prefix}.{key}" if key else prefix
        err = type(self)(self.message, key=key, file=self.file or file)
        return err


class ConfigError(_LocatedError):
    """The config is wrong: a key, a value, a bound, a reference to something undefined."""


class DataError(_LocatedError):
    """A measurement or load file is wrong: missing, unreadable, a bad column, NaNs, gaps."""


class TbmcalWarning(UserWarning):
    """Something the user should know about that does not stop the run."""


class RigidBodyModeWarning(TbmcalWarning):
    """A DOF has no stiffness path to ground: the model has a rigid-body (zero-frequency) mode."""


class TimeStepWarning(TbmcalWarning):
    """The time step is coarse for a mode inside the analysis band (omega*dt > 0.3)."""
