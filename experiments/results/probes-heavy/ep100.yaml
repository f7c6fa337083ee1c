extends: ../robust-ablation/heavy.yaml
learning:
  episodes: 100
