extends: normal
name: lam-merge
learning:
  operators: {lamarckian: true, specialize: 0.0, generalize: 0.0, avoid: 0.0, merge: 0.2}
