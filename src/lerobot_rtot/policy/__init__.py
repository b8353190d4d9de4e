"""A trained LeRobot policy as this package uses it: loaded from a checkpoint, run on robots, embedded for OOD."""
