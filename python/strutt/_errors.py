"""The exceptions of strutt: the CLI's exit codes as Python exceptions.

- :class:`InputError` (CLI exit 2): bad input — the case-file key or argument is named in
  ``.field``, the offending ``.value`` and the ``.allowed`` range in words;
- :class:`CheckFailed` (CLI exit 1): the analysis ran, but its own check failed (a mesh opens on
  the linear orbit, the case's pre-load falls short); the result is in ``.result``;
- :class:`NumericalError` (CLI exit 3): a numerical failure (what broke down and where).
"""

from typing import Any, Optional

__all__ = ["StruttError", "InputError", "NumericalError", "CheckFailed"]


class StruttError(Exception):
    """Base class of every strutt error."""

    #: The CLI's exit code for this error.
    exit_code = 1


class InputError(StruttError, ValueError):
    """Bad input: a case-file key or an argument outside its allowed range (CLI exit 2).

    Attributes:
        field: the key (dotted case-file path, e.g. ``train.mesh``, or the argument name,
            e.g. ``rpm``), or None when the parser could not name one.
        value: the offending value as written, or None.
        allowed: the allowed range or values, in words, or None.
        path: for a case given as a dict, where the refused key is (e.g.
            ``train.body[0].bogus``); else None.
    """

    exit_code = 2

    def __init__(
        self,
        message: str,
        field: Optional[str] = None,
        value: Optional[str] = None,
        allowed: Optional[str] = None,
    ) -> None:
        super().__init__(message)
        self.field = field
        self.value = value
        self.allowed = allowed
        self.path: Optional[str] = None


class NumericalError(StruttError, ArithmeticError):
    """A numerical failure (CLI exit 3): the message says what broke down and where."""

    exit_code = 3


class CheckFailed(StruttError):
    """The analysis ran but its check failed (CLI exit 1); the result is in ``.result``.

    Raised by :func:`strutt.response` when a mesh opens on the linear orbit and by
    :func:`strutt.preload` when the case's pre-load does not keep every mesh closed at every
    speed. Pass ``check=False`` to get the result back instead.
    """

    exit_code = 1

    def __init__(self, message: str, result: Any = None) -> None:
        super().__init__(message)
        self.result = result
