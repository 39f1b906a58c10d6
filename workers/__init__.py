"""Worker processes: the simulated cart (and, later, the RoI worker and trainers)."""
