"""A pack from start to finish: the step, the run loop with its stages and stop criteria, the
coarse-to-fine route, checkpoints, the secondary pass into negative space, the mirror, and the
baselines packed without simulation."""
