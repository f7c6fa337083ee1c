extends: normal
name: lam-generalize
learning:
  operators: {lamarckian: true, specialize: 0.0, generalize: 0.5, avoid: 0.0, merge: 0.0}
