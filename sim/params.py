"""The vehicle's parameter table (PX4 names where PX4 has the parameter, ``SIM_*`` for the scenario limits).

Values travel in PARAM_VALUE's float field; INT32 values are encoded bytewise (the int's four bytes reinterpreted as
a float), as PX4 does. Read-only parameters (the scenario's limits) echo their unchanged value on PARAM_SET, which
is how a MAVLink vehicle tells a client that a set failed.
"""

from __future__ import annotations

import math
import struct
from dataclasses import dataclass

from sim.scenario import SimLimits

__all__ = ["INT32", "REAL32", "ParamSpec", "ParamTable", "decode_param_value", "encode_param_value"]

REAL32 = 9  # MAV_PARAM_TYPE_REAL32
INT32 = 6  # MAV_PARAM_TYPE_INT32


@dataclass(frozen=True, kw_only=True)
class ParamSpec:
    """One parameter: name (<= 16 chars), MAV_PARAM_TYPE, default and valid range."""

    name: str
    type: int
    default: float
    low: float = -math.inf
    high: float = math.inf
    read_only: bool = False

    def __post_init__(self) -> None:
        if not 0 < len(self.name) <= 16:
            raise ValueError(f"name: must be 1-16 characters, got {self.name!r}")
        if self.type not in (REAL32, INT32):
            raise ValueError(f"type: must be REAL32 (9) or INT32 (6), got {self.type}")
        if not self.low <= self.default <= self.high:
            raise ValueError(f"default: {self.name} default {self.default} outside [{self.low}, {self.high}]")


def encode_param_value(value: float, param_type: int) -> float:
    """The float carried in PARAM_VALUE.param_value for a parameter of ``param_type``."""
    if param_type == INT32:
        return float(struct.unpack("<f", struct.pack("<i", int(value)))[0])
    return float(value)


def decode_param_value(raw: float, param_type: int) -> float:
    """Inverse of ``encode_param_value`` (for PARAM_SET)."""
    if param_type == INT32:
        return float(struct.unpack("<i", struct.pack("<f", raw))[0])
    return float(raw)


def _specs(limits: SimLimits) -> tuple[ParamSpec, ...]:
    top = limits.max_speed_mps
    return (
        ParamSpec(name="MIS_TAKEOFF_ALT", type=REAL32, default=2.5, low=0.0, high=1000.0),
        ParamSpec(name="RTL_RETURN_ALT", type=REAL32, default=0.0, low=0.0, high=1000.0),
        ParamSpec(name="COM_OF_LOSS_T", type=REAL32, default=1.0, low=0.0, high=60.0),
        ParamSpec(name="COM_OBL_RC_ACT", type=INT32, default=0, low=0, high=7),
        ParamSpec(name="COM_DISARM_LAND", type=REAL32, default=2.0, low=-1.0, high=20.0),
        ParamSpec(name="COM_DISARM_PRFLT", type=REAL32, default=10.0, low=-1.0, high=60.0),
        ParamSpec(name="NAV_ACC_RAD", type=REAL32, default=1.0, low=0.05, high=200.0),
        ParamSpec(name="MPC_XY_CRUISE", type=REAL32, default=limits.cruise_speed_mps, low=0.1, high=top),
        ParamSpec(name="MPC_XY_VEL_MAX", type=REAL32, default=top, low=0.1, high=top),
        ParamSpec(name="MPC_TKO_SPEED", type=REAL32, default=min(1.5, top), low=0.1, high=top),
        ParamSpec(name="MPC_LAND_SPEED", type=REAL32, default=min(0.7, top), low=0.1, high=top),
        ParamSpec(name="MPC_XY_P", type=REAL32, default=0.95, low=0.0, high=2.0),
        ParamSpec(name="MPC_Z_P", type=REAL32, default=1.0, low=0.0, high=1.5),
        # geofence breach action: 0 none, 1 warning, 2 hold, 3 return, 4 terminate, 5 land (PX4's default 2)
        ParamSpec(name="GF_ACTION", type=INT32, default=2, low=0, high=5),
        ParamSpec(name="MC_ORBIT_RAD_MAX", type=REAL32, default=1000.0, low=1.0, high=10000.0),
        ParamSpec(name="MC_ORBIT_YAW_MOD", type=INT32, default=0, low=0, high=4),
        ParamSpec(name="MAV_SYS_ID", type=INT32, default=1, low=1, high=1, read_only=True),
        ParamSpec(name="MAV_TYPE", type=INT32, default=2, low=2, high=2, read_only=True),
        ParamSpec(name="SYS_AUTOSTART", type=INT32, default=4001, low=4001, high=4001, read_only=True),
        ParamSpec(name="SIM_MAX_SPEED", type=REAL32, default=top, low=top, high=top, read_only=True),
        ParamSpec(name="SIM_MIN_SPEED", type=REAL32, default=limits.min_speed_mps, read_only=True),
        ParamSpec(name="SIM_MAX_ACCEL", type=REAL32, default=limits.max_accel_mps2, read_only=True),
        ParamSpec(name="SIM_MAX_YAWRATE", type=REAL32, default=limits.max_yaw_rate_dps, read_only=True),
        ParamSpec(name="SIM_MAX_PITCH", type=REAL32, default=limits.max_pitch_deg, read_only=True),
        ParamSpec(name="SIM_MAX_TURN", type=REAL32, default=limits.max_turn_deg, read_only=True),
        ParamSpec(name="SIM_RADIUS", type=REAL32, default=limits.radius_m, read_only=True),
        ParamSpec(name="SIM_SAFETY_MRGN", type=REAL32, default=limits.safety_margin_m, read_only=True),
    )


class ParamTable:
    """Ordered parameter store; index order is the PARAM_VALUE ``param_index``."""

    def __init__(self, limits: SimLimits) -> None:
        self.specs = _specs(limits)
        self._index = {spec.name: i for i, spec in enumerate(self.specs)}
        self._values = [spec.default for spec in self.specs]

    def __len__(self) -> int:
        return len(self.specs)

    def index_of(self, name: str) -> int | None:
        return self._index.get(name)

    def get(self, name: str) -> float:
        """Current value of parameter ``name`` (KeyError for an unknown name: a programming error)."""
        return self._values[self._index[name]]

    def value_at(self, index: int) -> float:
        return self._values[index]

    def set(self, name: str, value: float) -> bool:
        """Set ``name`` if writable and ``value`` is finite and in range; return whether it changed."""
        index = self._index.get(name)
        if index is None:
            return False
        spec = self.specs[index]
        if spec.read_only or not math.isfinite(value) or not spec.low <= value <= spec.high:
            return False
        self._values[index] = float(round(value)) if spec.type == INT32 else float(value)
        return True
