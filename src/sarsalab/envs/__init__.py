"""Environments.  They know nothing about learners: each exposes a compiled step kernel over
NumPy arrays, a model where one exists, and a Gymnasium face for everyone else."""

from sarsalab.envs.racetrack import ACTIONS, RaceTrack, Track, TrackError, load_track

__all__ = ["ACTIONS", "RaceTrack", "Track", "TrackError", "load_track"]
