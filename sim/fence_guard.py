"""Enforcement of the uploaded geofence (the model is ``sim.fence``), as PX4's navigator and commander do it.

- Loading, on every new fence plan (PX4 ``Geofence::_updateFence``): a zone that home violates is dropped with
  STATUSTEXT CRITICAL "Geofence invalid, doesn't contain Home position"; when flying with ``GF_ACTION`` != 0, so is
  a zone the vehicle's position violates ("... doesn't contain vehicle position"), so an upload never
  triggers a breach by itself. The upload is still accepted, and a download returns every item.
- Every step, armed and in the air: leaving the fence (the rising edge; once per breach) takes the action of
  ``GF_ACTION``: 0 none, 1 warning (the STATUSTEXT only), 2 hold (Hold where the vehicle stops), 3 return (RTL,
  to the closest rally point or home), 4 terminate, 5 land (Land where it is), each with STATUSTEXT CRITICAL
  "Geofence breached: <action>" (not for 0). An action never downgrades a return or landing in progress.
- Flight termination: the motors stop. The vehicle falls as fast as the model lets it (vertically, up to
  ``max_speed_mps``, accelerating at ``max_accel_mps2``), is disarmed on touching the ground (the impact is the
  one place the acceleration limit is broken), and cannot be armed again (PX4 needs a reboot). HEARTBEAT
  reports MAV_STATE_FLIGHT_TERMINATION.
- While outside the fence, SYS_STATUS clears the GEOFENCE health bit, and arming is refused unless
  ``GF_ACTION`` is 0 (PX4's pre-arm geofence check).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
import numpy.typing as npt

from sim import fence as fn
from sim.messages import CRITICAL, EMERGENCY
from sim.mission_protocol import FENCE
from sim.modes import Mode

if TYPE_CHECKING:
    from sim.autopilot import Autopilot

__all__ = ["arming_denied", "check_plan_fence", "reload_fence", "termination_velocity"]

FloatArray = npt.NDArray[np.float64]

NONE, WARNING, HOLD, RETURN, TERMINATE, LAND = 0, 1, 2, 3, 4, 5
_ACTION_TEXT = {WARNING: "warning only", HOLD: "holding", RETURN: "returning", TERMINATE: "flight termination"}
_ACTION_TEXT[LAND] = "landing"


def reload_fence(ap: Autopilot) -> None:
    """Build the active fence from the stored plan, dropping the zones PX4 drops (see the module docstring)."""
    plan = fn.fence_from_items(ap.protocol.plans[FENCE], ap.frames)
    home_enu = ap.frames.ned_to_enu((0.0, 0.0, 0.0))
    active, dropped = plan.keep_allowing(home_enu)
    for zone in dropped:
        ap.say(CRITICAL, "Geofence invalid, doesn't contain Home position")
        ap.event("geofence_zone_dropped", zone=zone.label, reason="home")
    flying = ap.state.armed and not ap.state.landed
    if flying and int(ap.params.get("GF_ACTION")) != NONE:
        active, dropped = active.keep_allowing(ap.pos_enu())
        for zone in dropped:
            ap.say(CRITICAL, "Geofence invalid, doesn't contain vehicle position")
            ap.event("geofence_zone_dropped", zone=zone.label, reason="current position")
    ap.fence = active
    ap.plan_fence_ok = active.allows(ap.pos_enu())


def _act(ap: Autopilot, action: int) -> None:
    if action == HOLD and ap.mode not in (Mode.LAND, Mode.RTL):
        ap.set_mode(Mode.HOLD, reason="geofence breach")
    elif action == RETURN and ap.mode not in (Mode.LAND, Mode.RTL):
        ap.set_mode(Mode.RTL, reason="geofence breach")
    elif action == LAND and ap.mode != Mode.LAND:
        ap.set_mode(Mode.LAND, reason="geofence breach")
    elif action == TERMINATE:
        ap.terminated = True
        ap.event("flight_termination", cause="geofence breach")
        ap.say(EMERGENCY, "Flight termination: motors off")


def check_plan_fence(ap: Autopilot) -> None:
    """The uploaded fence, every step: health bit, breach and clear events, the ``GF_ACTION`` on a breach."""
    if ap.terminated and ap.state.armed and ap.state.landed:
        ap.disarm()
    if ap.fence.empty:
        ap.plan_fence_ok = True
        return
    enu = ap.pos_enu()
    broken = ap.fence.violated(enu)
    if not broken:
        if not ap.plan_fence_ok:
            ap.event("geofence_clear", fence="plan")
        ap.plan_fence_ok = True
        return
    if not ap.plan_fence_ok:
        return
    ap.plan_fence_ok = False
    if not ap.state.armed or ap.state.landed:
        return
    action = int(ap.params.get("GF_ACTION"))
    ap.event(
        "geofence_breach",
        fence="plan",
        zones=[zone.label for zone in broken],
        action=action,
        pos_enu_m=[round(float(v), 3) for v in enu],
    )
    if action != NONE:
        ap.say(CRITICAL, f"Geofence breached: {_ACTION_TEXT.get(action, 'holding')}")
        _act(ap, action)


def arming_denied(ap: Autopilot) -> bool:
    """Arming refused: after a flight termination, or outside the fence unless ``GF_ACTION`` is 0."""
    if ap.terminated:
        return True
    if not ap.plan_fence_ok and int(ap.params.get("GF_ACTION")) != NONE:
        ap.say(CRITICAL, "Arming denied: vehicle outside geofence")
        return True
    return False


def termination_velocity(ap: Autopilot) -> FloatArray:
    """Motors off: fall straight down as fast as the model allows."""
    return np.array([0.0, 0.0, ap.vparams.max_speed_mps])
