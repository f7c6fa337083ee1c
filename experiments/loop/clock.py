"""The learning clock: how many generations the learner runs per executed episode.

The paper's clock is 1000 learning episodes per executed episode; with 50 strategies x 20
episodes that is one generation per executed episode. A slower or faster clock carries the
fraction over, so the learner never runs ahead of the world.

>>> c = LearningClock(learning_episodes_per_executed=500, episodes_per_generation=1000)
>>> [c.tick() for _ in range(5)]
[0, 1, 0, 1, 0]
>>> LearningClock(2500, 1000).tick(), LearningClock(0, 1000).tick()
(2, 0)
"""

from __future__ import annotations


class LearningClock:
    def __init__(self, learning_episodes_per_executed: int, episodes_per_generation: int) -> None:
        self.learning_episodes_per_executed = learning_episodes_per_executed
        self.episodes_per_generation = episodes_per_generation
        self._reset()

    def _reset(self) -> None:
        self._per_tick = self.learning_episodes_per_executed / self.episodes_per_generation
        self._owed = 0.0
        self._generations = 0

    def tick(self) -> int:
        """One executed episode has passed: the number of generations now due."""
        self._owed += self._per_tick
        due = 0
        while self._owed >= 1.0 - 1e-9:
            self._owed -= 1.0
            due += 1
        self._generations += due
        return due

    @property
    def generations(self) -> int:
        """Generations granted so far."""
        return self._generations
