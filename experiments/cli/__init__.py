"""The ``anytime`` command line."""

from .commands import main

__all__ = ["main"]
