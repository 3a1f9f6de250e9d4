"""Exception types used everywhere in imekf.

Every message names the field, the row or the step, and what was expected.
The command line prints ``error: <message>`` and exits with status 2.
"""


class ImekfError(Exception):
    """Base class of every error imekf raises on purpose."""


class ParameterError(ImekfError, ValueError):
    """A parameter or configuration value is invalid (names the field)."""


class InputDataError(ImekfError, ValueError):
    """A user file (CSV, Parquet, TOML) is malformed (names the column/row/key)."""


class DivergenceError(ImekfError, ArithmeticError):
    """An estimator diverged: a non-finite value or a covariance that is not
    positive definite. Carries the sample index and time."""

    def __init__(self, message: str, sample_index: int = -1, time: float = float("nan")):
        super().__init__(message)
        self.sample_index = sample_index
        self.time = time


class Terminated(KeyboardInterrupt):
    """SIGTERM, raised in the main thread by the ``imekf`` command and cleaned up like
    Ctrl-C (exit status 143 instead of 130)."""
