"""The files a run writes: checkpoints, model zips without pickle, and what a file holds."""
