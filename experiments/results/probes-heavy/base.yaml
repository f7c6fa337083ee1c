extends: ../robust-ablation/heavy.yaml
learning:
  elitism: 3
