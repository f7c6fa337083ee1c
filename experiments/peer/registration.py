"""The Gymnasium environment's id and entry points, apart from the environment, which loads the worlds:
``import anytime_learning`` registers it with Gymnasium without importing either."""

from __future__ import annotations

from types import ModuleType

ENV_ID = "anytime_learning/Tracking-v0"
MODULE = "anytime_learning.experiments.peer.env"


def register(gym: ModuleType) -> None:
    """Register ``ENV_ID`` with the ``gymnasium`` module ``gym`` (once)."""
    if ENV_ID not in gym.registry:
        gym.register(ENV_ID, entry_point=f"{MODULE}:make_env", vector_entry_point=f"{MODULE}:make_vec_env",
                     kwargs={"world": "model", "scenario": "normal"})  # fmt: skip
