extends: normal
name: lam-psp01
learning:
  strength_rate: 0.01
  operators: {lamarckian: true}
