"""The one MAVLink dialect the ground link speaks: MAVLink 2, ``common``, from pymavlink.

Every module builds messages through :data:`dialect`, so the whole package uses one set of classes whatever
dialect ``pymavlink.mavutil`` selected globally. Incoming messages are read only through ``get_type()`` and their
fields, so they may come from any dialect.
"""

from __future__ import annotations

from typing import Any

from pymavlink.dialects.v20 import common as dialect

__all__ = ["dialect", "is_from", "is_to_us"]


def is_from(msg: Any, system_id: int, component_id: int) -> bool:
    """True when ``msg`` was sent by ``system_id``/``component_id`` (component 0 matches any component)."""
    if msg.get_srcSystem() != system_id:
        return False
    return component_id == 0 or msg.get_srcComponent() == component_id


def is_to_us(msg: Any, system_id: int, component_id: int) -> bool:
    """True when ``msg`` is broadcast or addressed to our ``system_id``/``component_id``."""
    target_system = getattr(msg, "target_system", 0)
    target_component = getattr(msg, "target_component", 0)
    if target_system not in (0, system_id):
        return False
    return target_component in (0, component_id)
