extends: normal
name: lam-avoid
learning:
  operators: {lamarckian: true, specialize: 0.0, generalize: 0.0, avoid: 0.3, merge: 0.0}
