"""The monitors' settings (``monitor:`` in a scenario)."""

from __future__ import annotations

from dataclasses import dataclass, field


@dataclass(frozen=True)
class MonitorConfig:
    window: int = field(default=50, metadata={"min": 2, "max": 100_000, "doc": "the paper: 50 samples"})
    alpha: float = field(default=0.05, metadata={"min": 0.0, "max": 1.0})
    test_every: int = field(default=25, metadata={"min": 1, "max": 100_000, "doc": "samples between tests"})
    speed: bool = True
    turn: bool = field(default=False, metadata={"doc": "also monitor the target's turn distribution [RG94]"})
