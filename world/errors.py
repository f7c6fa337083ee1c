"""The one error type for bad input from a user's files or command line."""

from __future__ import annotations


class InputError(ValueError):
    """Bad input; ``str(e)`` is the one line a user sees.

    Control characters from a hostile key, value or path are escaped, so the message stays one line:

    >>> str(InputError("s.yaml: a\\nb: unknown key"))
    's.yaml: a\\\\nb: unknown key'
    """

    def __init__(self, message: str) -> None:
        super().__init__("".join(c if c.isprintable() else repr(c)[1:-1] for c in str(message)))
