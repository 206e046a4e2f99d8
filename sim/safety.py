"""Checks run after every simulation step: mode transitions and timers, the geofence, and collisions.

- Take-off complete -> Hold; mission complete -> Hold (MISSION_CURRENT keeps the last seq, state complete).
- Auto-disarm ``COM_DISARM_LAND`` s after touchdown, and ``COM_DISARM_PRFLT`` s after arming without take-off.
- Offboard: no setpoint for ``COM_OF_LOSS_T`` s -> failsafe by ``COM_OBL_RC_ACT`` (3 RTL, 4 Land, otherwise Hold).
- Geofence = the scenario bounds: a breach switches to Hold (target clamped back inside) with a STATUSTEXT, and
  clears the GEOFENCE health bit until the vehicle is back inside.
- Collision: the vehicle's centre closer than ``vehicle.radius_m`` to a static obstacle surface or a moving
  sphere: STATUSTEXT CRITICAL and a log event, once per contact.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from sim.messages import CRITICAL, INFO, WARNING
from sim.mission_exec import COMPLETE
from sim.modes import Mode

if TYPE_CHECKING:
    from sim.autopilot import Autopilot

__all__ = ["check_collisions", "check_fence", "check_transitions"]

_FAILSAFE_MODES = {3: Mode.RTL, 4: Mode.LAND}


def _disarm_timers(ap: Autopilot) -> None:
    state, p = ap.state, ap.params
    if not state.armed:
        return
    if not state.landed:
        ap.flew, ap.landed_since_s = True, None
        return
    if ap.flew:
        if ap.landed_since_s is None:
            ap.landed_since_s = ap.t_s
            ap.event("landed")
            ap.say(INFO, "Landing detected")
        delay = p.get("COM_DISARM_LAND")
        if delay >= 0 and ap.t_s - ap.landed_since_s >= delay and ap.disarm():
            ap.say(INFO, "Disarmed by landing")
        return
    delay = p.get("COM_DISARM_PRFLT")
    taking_off = ap.mode in (Mode.TAKEOFF, Mode.MISSION, Mode.OFFBOARD) and ap.phase != "hold"
    if delay > 0 and not taking_off and ap.t_s - ap.armed_at_s >= delay and ap.disarm():
        ap.say(INFO, "Disarmed: no take-off after arming")


def check_transitions(ap: Autopilot) -> None:
    """Mode ends and timers (see the module docstring)."""
    _disarm_timers(ap)
    pos = ap.pos()
    settled = abs(ap.state.vel_ned_mps[2]) <= ap.vparams.max_accel_mps2 * ap.dt_s
    if ap.mode == Mode.TAKEOFF and ap.state.armed and abs(pos[2] - ap.takeoff_down_m) < 0.15 and settled:
        ap.set_mode(Mode.HOLD, reason="takeoff complete")
    if ap.mode == Mode.MISSION and ap.mission.state == COMPLETE:
        ap.set_mode(Mode.HOLD, reason="mission complete")
        final = ap.mission.last_waypoint_ned()
        if final is not None and not ap.state.landed:
            ap.hold_target = ap.clamp_ned(final)  # hold at the last waypoint, not where it was reached
        ap.say(INFO, "Mission finished")
    if ap.mode == Mode.OFFBOARD and not ap.offboard_streaming():
        action = int(ap.params.get("COM_OBL_RC_ACT"))
        target = _FAILSAFE_MODES.get(action, Mode.HOLD)
        ap.set_mode(target, reason="offboard setpoints lost")
        ap.event("failsafe", cause="offboard loss", action=target.name)
        ap.say(WARNING, f"Failsafe: offboard lost, {target.name}")


def check_fence(ap: Autopilot) -> None:
    """The bounds as a geofence: breach -> Hold inside the bounds, STATUSTEXT, health bit cleared."""
    inside = ap.world.inside_bounds(ap.pos_enu(), tolerance_m=1e-3)
    if inside:
        if not ap.fence_ok:
            ap.event("geofence_clear")
        ap.fence_ok = True
        return
    if not ap.fence_ok:
        return
    ap.fence_ok = False
    ap.event("geofence_breach", pos_enu_m=[round(float(v), 3) for v in ap.pos_enu()])
    ap.say(CRITICAL, "Geofence breached: holding")
    if ap.mode not in (Mode.LAND, Mode.RTL):
        ap.set_mode(Mode.HOLD, reason="geofence breach")
        ap.hold_target = ap.clamp_ned(ap.pos(), margin_m=ap.scenario.limits.r_safe_m)  # back inside


def check_collisions(ap: Autopilot) -> None:
    """Exact distances to every obstacle; a contact is reported once, when it starts."""
    enu = ap.pos_enu()
    radius = ap.scenario.limits.radius_m
    distances = ap.world.static_distances_m(enu)
    touching: dict[str, float] = {}
    if distances.size:
        index = int(np.argmin(distances))
        if distances[index] < radius:
            touching[ap.world.static_labels[index]] = float(distances[index])
    for key, distance in ap.world.dynamic_distances_m(enu, ap.t_s).items():
        if distance < radius:
            touching[key] = distance
    for key, distance in touching.items():
        if key not in ap.colliding:
            ap.event(
                "collision", obstacle=key, distance_m=round(distance, 4), pos_enu_m=[round(float(v), 3) for v in enu]
            )
            ap.say(CRITICAL, f"COLLISION with {key}: {distance:.2f} m")
    ap.colliding = set(touching)
