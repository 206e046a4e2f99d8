"""The ground side of MAVLink: mission transfer, commands, telemetry and offboard streaming (pymavlink only)."""

__all__: list[str] = []
