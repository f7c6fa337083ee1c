extends: ../robust-ablation/heavy.yaml
learning:
  bid_bias: 1.0
