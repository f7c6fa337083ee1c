"""SAMUEL: a genetic algorithm over sets of condition-action rules, trained on the kinematic model."""
