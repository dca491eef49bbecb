"""The thesis's simulated campaigns: data files of tests and controller targets, and the
runners that turn them into results."""
