extends: ../robust-ablation/heavy.yaml
learning:
  strength_conflict: false
