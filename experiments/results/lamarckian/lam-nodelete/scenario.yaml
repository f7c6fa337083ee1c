extends: normal
name: lam-nodelete
learning:
  operators: {lamarckian: true, delete: false}
