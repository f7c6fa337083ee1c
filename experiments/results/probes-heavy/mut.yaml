extends: ../robust-ablation/heavy.yaml
learning:
  operators: {mutation: 0.05, creep: 0.1}
