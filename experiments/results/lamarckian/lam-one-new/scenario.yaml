extends: normal
name: lam-one-new
learning:
  operators: {lamarckian: true, new_rules: 1}
