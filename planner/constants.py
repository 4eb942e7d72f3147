"""Physical constants shared by every stage (SI units, world z up)."""

GRAVITY = 9.81  # m/s^2: standard gravity, acting along -z of the world
GRAVITY_VECTOR = (0.0, 0.0, -GRAVITY)  # m/s^2: the gravity acceleration in the world frame
