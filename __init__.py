"""Anytime learning (Grefenstette & Ramsey, 1992): SAMUEL learns on a kinematic model while an
execution system plays its strategies in a Pymunk world, and a monitor keeps the model honest."""

__version__ = "0.2.0"
