extends: ../robust-ablation/heavy.yaml
learning:
  selection: threshold
