"""The generation's operators, built by name from the registry (``operators.OPERATORS``) and the
operator settings, in the manner of a DEAP toolbox.

The Lamarckian operators run per strategy, in a fresh random order, each at its rate. A child is made
by the ``offspring`` operators in the configured order: crossover pairs the parents, then each child
goes through the rest. The paper's order (``config.OFFSPRING``) runs as one compiled call
(``learning.breed``), which makes the children that calling its registered operators one by one makes, with the
same draws (``tests/test_toolbox.py``); any other order calls the registered operators one by one.
"""

from __future__ import annotations

from collections import Counter
from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from ..agents.rules import Strategy
from .breed import breed
from .config import OFFSPRING, LearnerConfig
from .operators import OPERATORS, Experience, Operator, delete


@dataclass(frozen=True)
class Toolbox:
    """What one generation calls. Build it with :func:`toolbox`."""

    config: LearnerConfig
    lamarckian: tuple[Operator, ...]
    offspring: tuple[Operator, ...]

    @property
    def fused(self) -> bool:
        """The offspring operators are the paper's, in its order: one compiled call makes the children."""
        return tuple(o.name for o in self.offspring) == OFFSPRING

    def lamarck(self, st: Strategy, exp: Experience, labels: np.ndarray, rng: np.random.Generator,
                counts: Counter[str]) -> tuple[Strategy, np.ndarray]:  # fmt: skip
        """New rules from ``st``'s experience, at most ``new_rules`` and never past ``max_rules``; each new
        rule is a cluster of its own."""
        c, o = self.config, self.config.operators
        room = min(o.new_rules, c.max_rules - len(st))  # a strategy at the cap gets no new rule (DELETE may be off)
        new: list[Strategy] = []
        for i in rng.permutation(len(self.lamarckian)):
            lam = self.lamarckian[i]
            if len(new) >= room or rng.random() >= getattr(o, lam.gate):
                continue
            made = lam.apply((st,), exp, rng, c)[: room - len(new)]
            if made:  # a count only for an operator that made something
                new += made
                counts[lam.name] += len(made)
        if not new:
            return st, labels
        base = labels.max(initial=-1) + 1
        return Strategy.concat([st, *new], st.name), np.concatenate([labels, base + np.arange(len(new))])

    def tidy(self, st: Strategy, labels: np.ndarray, counts: Counter[str]) -> tuple[Strategy, np.ndarray]:
        """DELETE (with the Lamarckian operators, which make the rules it deletes): idle and weak rules go."""
        c, o = self.config, self.config.operators
        if not (o.delete and o.lamarckian):
            return st, labels
        keep = delete(st, o.incubation, o.delete_activity, o.delete_strength, c.sd_weight)  # the registered DELETE's
        # own function: the generation needs the rules kept, to keep their cluster labels with them
        if len(keep) == len(st):
            return st, labels
        counts["delete"] += len(st) - len(keep)
        return st.take(keep), labels[keep]

    def breed(self, pop: list[Strategy], labels: list[np.ndarray], parents: np.ndarray, n_children: int,
              rng: np.random.Generator) -> tuple[list[Strategy], int, int]:  # fmt: skip
        """The children of ``parents`` (pairs ``k, k + 1``, an odd last one with the first): (children,
        crossovers, rules the housekeeping dropped)."""
        c, o = self.config, self.config.operators
        if self.fused:
            return breed(pop, labels, parents, n_children, rng, o.crossover, o.mutation, o.creep, c.sd_weight, c.max_rules)
        return self._one_by_one(pop, labels, parents, n_children, rng)

    def _one_by_one(self, pop: list[Strategy], labels: list[np.ndarray], parents: np.ndarray, n_children: int,
                    rng: np.random.Generator) -> tuple[list[Strategy], int, int]:  # fmt: skip
        c = self.config
        pairing = self.offspring[0] if self.offspring and self.offspring[0].arity == 2 else None
        rest = self.offspring[1:] if pairing else self.offspring
        children, crossed = [], 0
        for k in range(0, len(parents), 2):
            a, b = parents[k], parents[k + 1] if k + 1 < len(parents) else parents[0]
            if pairing is not None and rng.random() < getattr(c.operators, pairing.gate):
                crossed += 1
                children += pairing.apply((pop[a], pop[b]), None, rng, c, (labels[a], labels[b]))
            else:
                children += [pop[a].copy(), pop[b].copy()]
        out, dropped = [], 0
        for child in children[:n_children]:
            n = len(child)
            for o in rest:
                (child,) = o.apply((child,), None, rng, c)
            dropped += n - len(child)
            out.append(child)
        return out, crossed, dropped


@lru_cache(maxsize=8)
def toolbox(config: LearnerConfig) -> Toolbox:
    """The registry's operators that ``config`` names: the Lamarckian ones (``lamarckian_operators``, with
    ``lamarckian``) and the offspring operators (``offspring``), each in the order listed."""
    o = config.operators
    lamarckian = tuple(OPERATORS[name] for name in o.lamarckian_operators) if o.lamarckian else ()
    return Toolbox(config, lamarckian, tuple(OPERATORS[name] for name in config.operators.offspring))
