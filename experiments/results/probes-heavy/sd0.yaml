extends: ../robust-ablation/heavy.yaml
learning:
  sd_weight: 0.0
