"""The human-like demonstration generator: minimum-jerk paths through via-points, human variability, recording."""
