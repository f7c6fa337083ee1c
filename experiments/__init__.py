"""Scenarios, the anytime loop, studies, evaluation, recordings and the ``anytime`` command."""
