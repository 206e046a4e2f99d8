"""Mission items as JSON (``msf-mission/1``): what ``msf-gcs mission download --out`` writes and the API answers."""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

from vehicle_link import MissionItem

__all__ = ["MISSION_FORMAT", "mission_document", "mission_item_json"]

MISSION_FORMAT = "msf-mission/1"


def mission_item_json(item: MissionItem) -> dict[str, Any]:
    """One item's fields; NaN params (the vehicle's default) as null."""
    fields = {
        "seq": item.seq,
        "frame": item.frame,
        "command": item.command,
        "current": item.current,
        "autocontinue": item.autocontinue,
        "param1": item.param1,
        "param2": item.param2,
        "param3": item.param3,
        "param4": item.param4,
        "x_dege7": item.x_dege7,
        "y_dege7": item.y_dege7,
        "z_m": item.z_m,
        "mission_type": item.mission_type,
    }
    return {k: (None if isinstance(v, float) and math.isnan(v) else v) for k, v in fields.items()}


def mission_document(items: Sequence[MissionItem]) -> dict[str, Any]:
    return {"format": MISSION_FORMAT, "items": [mission_item_json(item) for item in items]}
