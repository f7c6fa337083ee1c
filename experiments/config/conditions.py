"""The lesion study's conditions, named apart from their configuration: the command line offers them
without loading the worlds (``anytime --help`` answers at once)."""

CONDITIONS = ("baseline", "anytime", "anytime_model")
