# The target's turn range changes, its speed does not (Ramsey & Grefenstette 1994's second
# monitor). Each new heading is the current one +- up to max_turn_deg; the turn monitor tests the
# target's sensed course changes against a uniform distribution of that range and, on a change,
# restarts learning with the range it measured. turns-off.yaml is the same without it.
extends: table1
name: turns

monitor:
  turn: true

anytime:
  schedule:
    - {first: 1, last: 50, mean: 250.0, sd: 33.3}
    - {first: 51, last: 250, mean: 250.0, sd: 33.3, max_turn_deg: 10.0}
    - {first: 251, last: 450, mean: 250.0, sd: 33.3, max_turn_deg: 180.0}
    - {first: 451, last: 650, mean: 250.0, sd: 33.3, max_turn_deg: 30.0}
    - {first: 651, last: 700, mean: 250.0, sd: 33.3}
