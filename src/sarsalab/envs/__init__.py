"""Environments.  They know nothing about learners: each exposes a compiled step kernel over
NumPy arrays, a model where one exists, and a Gymnasium face for everyone else.

``gymnasium.make("sarsalab/RaceTrack-v0", track="large")`` and
``gymnasium.make("sarsalab/Robot-v0", kind="circles")`` work once sarsalab is imported.
"""

from sarsalab.envs.racetrack import ACTIONS, RaceTrack, Track, TrackError, load_track

try:
    import gymnasium

    if "sarsalab/RaceTrack-v0" not in gymnasium.registry:
        gymnasium.register(
            id="sarsalab/RaceTrack-v0", entry_point="sarsalab.envs.racetrack:RaceTrack"
        )
    if "sarsalab/Robot-v0" not in gymnasium.registry:
        gymnasium.register(
            id="sarsalab/Robot-v0", entry_point="sarsalab.envs.robot.gym_env:RobotEnv"
        )
except ImportError:  # pragma: no cover
    pass

__all__ = ["ACTIONS", "RaceTrack", "Track", "TrackError", "load_track"]
