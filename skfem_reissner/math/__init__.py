"""Rotations (unit quaternions, exponential and logarithm, tangent maps) and
the small compiled 3 x 3 algebra of the kernels."""
