extends: normal
name: lam-incubation20
learning:
  operators: {lamarckian: true, incubation: 20}
