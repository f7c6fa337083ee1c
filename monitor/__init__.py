"""The execution system's monitor: observation, change tests, model fitting, gap diagnosis."""
