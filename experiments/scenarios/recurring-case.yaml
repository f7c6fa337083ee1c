# recurring.yaml with case-based restarts (Ramsey & Grefenstette 1994): a quarter of the new
# population survives, an eighth each is default and random, and half comes from the case memory
# (the best strategies of the five nearest environments met before).
extends: recurring
name: recurring-case

learning:
  restart:
    policy: case
