"""Learners: a rule (sarsalab.rules) driving an approximator (sarsalab.approx) on an
environment (sarsalab.envs), in one compiled loop per run."""
