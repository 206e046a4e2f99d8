"""ORCA-3D (RVO2-3D, ``jt-pyrvo23d``, the ``bench`` extra) as a baseline avoider.

Each tick a fresh RVO2-3D simulator holds the vehicle and every ADS-B track as agents (the tracks with their
reported velocity as both velocity and preference); the vehicle's preferred velocity is what pure pursuit of the
global path wants (``planners.apf`` with no repulsion), and ORCA's new velocity for it replaces that wish before
the same static shield and limit shaping every avoider goes through. ORCA assumes the others take half of each
avoidance; these obstacles never react, which is the weakness the benchmark measures. Reference: van den Berg et
al., "Reciprocal n-body collision avoidance" (ISRR 2009); RVO2-3D by the same group.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from msf_gcs.flight.avoiders import AvoiderStats, AvoiderStep, count_events
from msf_gcs.flight.plan import FlightPlan
from planners import ApfParams, ApfWorld, OwnState, Tracks
from planners.apf import initial_state, step
from planners.apf_kernels import warm_up

__all__ = ["OrcaAvoider", "orca_available"]

Vec = npt.NDArray[np.float64]


def orca_available() -> bool:
    try:
        import rvo23d  # noqa: F401
    except ImportError:
        return False
    return True


class OrcaAvoider:
    """Pure pursuit of the path with ORCA's velocity for the vehicle (see the module docstring)."""

    def __init__(
        self,
        plan: FlightPlan,
        *,
        time_horizon_s: float = 2.0,
        neighbor_dist_m: float = 10.0,
        margin_m: float = 0.2,
        dt_s: float = 0.05,
    ) -> None:
        import rvo23d

        self._rvo = rvo23d
        self.name = "orca"
        self.plan = plan
        self.params = ApfParams(repulsion="none", shield_dynamic=False, replan=False, hurry_frac=0.0)
        self.world = ApfWorld.from_scenario(plan.scenario)
        self.state = initial_state(plan.path_enu_m, plan.scenario.vehicle, self.params)
        self.stats = AvoiderStats()
        warm_up()
        self.time_horizon_s = time_horizon_s
        self.neighbor_dist_m = neighbor_dist_m
        self.margin_m = margin_m
        self.dt_s = dt_s

    def _orca(self, pos: Vec, vel: Vec, want: Vec, tracks: Tracks, t_s: float) -> Vec:
        if len(tracks) == 0:
            return want
        vehicle = self.plan.scenario.vehicle
        max_speed = vehicle.max_speed_mps * self.params.speed_frac
        sim = self._rvo.PyRVOSimulator(
            self.dt_s, self.neighbor_dist_m, 16, self.time_horizon_s, vehicle.radius_m + self.margin_m, max_speed,
            (0.0, 0.0, 0.0),
        )  # fmt: skip
        me = sim.addAgent(tuple(float(v) for v in pos), velocity=tuple(float(v) for v in vel))
        sim.setAgentPrefVelocity(me, tuple(float(v) for v in want))
        ages = np.maximum(t_s - tracks.t_s, 0.0)
        for p, v, r in zip(
            tracks.pos_enu_m + tracks.vel_enu_mps * ages[:, None], tracks.vel_enu_mps, tracks.radius_m, strict=True
        ):
            other = sim.addAgent(
                tuple(float(x) for x in p), radius=float(r), maxSpeed=float(np.linalg.norm(v)) + 1e-3,
                velocity=tuple(float(x) for x in v),
            )  # fmt: skip
            sim.setAgentPrefVelocity(other, tuple(float(x) for x in v))
        sim.doStep()
        return np.array(sim.getAgentVelocity(me), dtype=np.float64)

    def step(self, own: OwnState, tracks: Tracks, t_s: float) -> AvoiderStep:
        result = step(self.state, own, tracks, self.world, self.params, t_s, want_filter=self._orca)
        self.state = result.state
        count_events(self.stats, list(result.events), t_s)
        return AvoiderStep(command=result.command, mode=self.state.mode, events=result.events)
