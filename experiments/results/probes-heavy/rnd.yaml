extends: ../robust-ablation/heavy.yaml
learning:
  initial: {default: 0.0, random: 1.0}
