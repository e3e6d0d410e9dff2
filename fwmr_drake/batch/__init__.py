"""The batch layer: a vectorized numpy simulator of the planar closed loop, on the core's functions."""
