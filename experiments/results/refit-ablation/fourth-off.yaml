extends: fourth.yaml
name: fourth-off
monitor:
  calibration: {refit_first: 0}
