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

    def __init__(
        self,
        message: str,
        *,
        key: str | None = None,
        file: str | None = None,
        source: str | None = None,
    ):
        self.message = message
        self.key = key
        self.file = file
        self.source = source
        super().__init__(self._compose())

    def _compose(self) -> str:
        parts = [p for p in (self.file, self.key) if p]
        text = ": ".join([*parts, self.message])
        return f"{text} (in {self.source})" if self.source else text

    def __str__(self) -> str:
        return self._compose()

    def located(self, *, file: str | None = None, prefix: str | None = None):
        """The same error with the config file and/or a key prefix filled in.

        An error that already names another file (a log) keeps it as its ``source``, so the
        message names both: ``config.yaml: sensors[0].channel: ... (in log.csv)``.
        """
        key = self.key
        if prefix:
            key = f"{prefix}.{key}" if key else prefix
        own, source = self.file, self.source
        if file and own and own != file and key:
            own, source = file, source or self.file
        return type(self)(self.message, key=key, file=own or file, source=source)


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


class FitWarning(TbmcalWarning):
    """A finished fit is probably wrong: one reason of its ``verdict: suspect``."""
