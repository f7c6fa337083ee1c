"""One live progress display (tqdm, with an ETA) for the long commands.

It draws only on a terminal; in a log or under a test the commands stay quiet and print their
one-line summaries instead.
"""

from __future__ import annotations

import sys
from typing import Any

from tqdm import tqdm


def bar(total: int, desc: str, unit: str, enabled: bool = True) -> Any:
    """A tqdm bar on stderr; disabled (a no-op) off a terminal or when ``enabled`` is false."""
    return tqdm(total=total, desc=desc, unit=unit, file=sys.stderr, dynamic_ncols=True, leave=True,
                disable=None if enabled else True, smoothing=0.05)  # fmt: skip
