"""Physical constants shared by every stage (SI units, world z up)."""

GRAVITY = 9.81  # m/s^2: standard gravity, acting along -z of the world
