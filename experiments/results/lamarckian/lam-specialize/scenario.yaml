extends: normal
name: lam-specialize
learning:
  operators: {lamarckian: true, specialize: 0.5, generalize: 0.0, avoid: 0.0, merge: 0.0}
