"""A MAVLink-speaking kinematic quadrotor that plays a PX4 autopilot (pymavlink and numpy only)."""

__all__: list[str] = []
