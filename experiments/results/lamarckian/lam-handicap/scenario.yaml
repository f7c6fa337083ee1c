extends: normal
name: lam-all
learning:
  operators: {lamarckian: true}
