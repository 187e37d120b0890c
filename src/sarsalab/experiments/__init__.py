"""Experiment infrastructure: a resumable results store, parallel sweeps and progress output."""
