# Environments that come back (Ramsey & Grefenstette 1994): the target's speed distribution
# alternates between the normal and the fast case, then a slow spell, then the fast case again.
# With learning.restart.policy: paper (this file) a restart keeps half the population and fills
# the rest with default and random strategies; recurring-case.yaml seeds a restart from the
# strategies that did best in the nearest environments seen before.
extends: table1
name: recurring

anytime:
  conditions: [anytime]
  schedule:
    - {first: 1, last: 100, mean: 250.0, sd: 33.3}
    - {first: 101, last: 220, mean: 450.0, sd: 10.0}
    - {first: 221, last: 340, mean: 250.0, sd: 33.3}
    - {first: 341, last: 460, mean: 450.0, sd: 10.0}
    - {first: 461, last: 580, mean: 50.0, sd: 16.6}
    - {first: 581, last: 700, mean: 450.0, sd: 10.0}
