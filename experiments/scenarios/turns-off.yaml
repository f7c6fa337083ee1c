# turns.yaml with the turn monitor off: only the speed monitor runs, and the target's speed never changes.
extends: turns
name: turns-off

monitor:
  turn: false

anytime:
  conditions: [anytime]
