"""Test helpers: a scripted ground station that builds addressed MAVLink messages, scenario fixtures, MAVSDK."""

from __future__ import annotations

import asyncio
import socket
from pathlib import Path
from typing import Any

from pymavlink.dialects.v20 import common as mavlink

from sim.autopilot import Autopilot
from sim.messages import Outgoing
from sim.scenario import SimScenario, read_scenario

REPO = Path(__file__).resolve().parents[2]
SCENARIOS = REPO / "scenarios"


def scenario(name: str = "paper-map1") -> SimScenario:
    return read_scenario(SCENARIOS / f"{name}.json")


class Gcs:
    """Builds messages as a ground station with the given ids would send them (header set by packing)."""

    def __init__(self, system: int = 245, component: int = 190) -> None:
        self.mav = mavlink.MAVLink(None, srcSystem=system, srcComponent=component)

    def __getattr__(self, name: str) -> Any:
        encode = getattr(self.mav, f"{name}_encode")

        def build(*args: Any, **kwargs: Any) -> Any:
            msg = encode(*args, **kwargs)
            msg.pack(self.mav)
            return msg

        return build

    def command(self, command: int, *params: float) -> Any:
        values = [*params, *([0.0] * (7 - len(params)))]
        return self.command_long(1, 1, command, 0, *values)


def of_type(outgoing: list[Outgoing], kind: str) -> list[Any]:
    return [o.msg for o in outgoing if o.msg.get_type() == kind]


def run_for(ap: Autopilot, seconds: float) -> list[Outgoing]:
    """Advance the autopilot tick by tick for ``seconds`` of simulation time, collecting its broadcasts."""
    out: list[Outgoing] = []
    end = ap.t_s + seconds
    while ap.t_s < end - 1e-9:
        out.extend(ap.on_tick(ap.t_s + ap.dt_s))
    return out


def command_ack(ap: Autopilot, gcs: Gcs, command: int, *params: float) -> int:
    """Send a COMMAND_LONG; check exactly one COMMAND_ACK comes back to the sender; return its result."""
    acks = of_type(ap.on_message(gcs.command(command, *params), ap.t_s), "COMMAND_ACK")
    assert len(acks) == 1 and acks[0].command == command
    assert (acks[0].target_system, acks[0].target_component) == (245, 190)
    return int(acks[0].result)


def airborne(scenario_: SimScenario, altitude_m: float = 3.0) -> tuple[Autopilot, Gcs]:
    """An autopilot armed, taken off to ``altitude_m`` and holding there, and its ground station."""
    import math

    from sim.modes import Mode

    ap, gcs = Autopilot(scenario_), Gcs()
    ap.params.set("MIS_TAKEOFF_ALT", altitude_m)
    assert command_ack(ap, gcs, 400, 1) == 0
    assert command_ack(ap, gcs, 22, *([math.nan] * 7)) == 0
    run_checked(ap, 15.0, stop=lambda a: a.mode == Mode.HOLD)
    assert ap.mode == Mode.HOLD and not ap.state.landed
    return ap, gcs


def send_setpoint(
    ap: Autopilot,
    gcs: Gcs,
    mask: int,
    *,
    pos: tuple[float, float, float] = (0, 0, 0),
    vel: tuple[float, float, float] = (0, 0, 0),
) -> None:
    """One SET_POSITION_TARGET_LOCAL_NED (LOCAL_NED) with ``mask``."""
    ap.on_message(gcs.set_position_target_local_ned(0, 1, 1, 1, mask, *pos, *vel, 0, 0, 0, 0, 0), ap.t_s)


def stream_setpoints(
    ap: Autopilot, gcs: Gcs, seconds: float, mask: int, **kwargs: tuple[float, float, float]
) -> list[Outgoing]:
    """Setpoints at 20 Hz (simulation time) for ``seconds``, every step checked against the limits."""
    out: list[Outgoing] = []
    for _ in range(round(seconds / 0.05)):
        send_setpoint(ap, gcs, mask, **kwargs)
        out += run_checked(ap, 0.05)
    return out


def free_udp_port() -> int:
    """An ephemeral UDP port that was free a moment ago (never a fixed port)."""
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as sock:
        sock.bind(("127.0.0.1", 0))
        port: int = sock.getsockname()[1]
        return port


class RunningSim:
    """A ``Simulator`` running in a background thread (``with RunningSim(...) as sim:``)."""

    def __init__(self, scenario_: SimScenario, urls: list[str], speedup: float, **kwargs: Any) -> None:
        import threading

        from sim import Simulator, parse_url

        self.sim = Simulator(scenario_, [parse_url(u) for u in urls], speedup=speedup, **kwargs)
        self._thread = threading.Thread(target=self.sim.run, name="sim", daemon=True)

    def __enter__(self) -> Any:
        self._thread.start()
        return self.sim

    def __exit__(self, *exc: Any) -> None:
        self.sim.stop()
        self._thread.join(timeout=10)
        self.sim.close()


class Client:
    """A pymavlink ground station on ``udpin`` (the simulator sends to it first, like PX4 SITL)."""

    def __init__(self, port: int, system: int = 245, component: int = 190) -> None:
        from pymavlink import mavutil

        self.conn = mavutil.mavlink_connection(
            f"udpin:127.0.0.1:{port}", source_system=system, source_component=component
        )
        self.last_boot_ms = 0

    def recv(self, kind: str | list[str], timeout_s: float = 10.0, condition: Any = None) -> Any:
        import time

        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            msg = self.conn.recv_match(blocking=True, timeout=0.1)
            if msg is None:
                continue
            boot = getattr(msg, "time_boot_ms", None)
            if boot is not None:
                self.last_boot_ms = int(boot)
            kinds = [kind] if isinstance(kind, str) else kind
            if msg.get_type() in kinds and (condition is None or condition(msg)):
                return msg
        raise TimeoutError(f"no {kind} within {timeout_s} s")

    def command(self, command: int, *params: float) -> Any:
        values = [*params, *([0.0] * (7 - len(params)))]
        self.conn.mav.command_long_send(1, 1, command, 0, *values)
        return self.recv("COMMAND_ACK", condition=lambda m: m.command == command)

    def close(self) -> None:
        self.conn.close()


def run_checked(ap: Autopilot, seconds: float, stop: Any = None) -> list[Outgoing]:
    """``run_for`` that checks every step against the scenario's limits (ground truth, not telemetry)."""
    import math

    limits = ap.scenario.limits
    slope = math.tan(math.radians(limits.max_pitch_deg))
    out: list[Outgoing] = []
    end = ap.t_s + seconds
    while ap.t_s < end - 1e-9:
        before = ap.state
        out.extend(ap.on_tick(ap.t_s + ap.dt_s))
        n, e, d = ap.state.vel_ned_mps
        speed = math.sqrt(n * n + e * e + d * d)
        assert speed <= limits.max_speed_mps * (1 + 1e-9), (ap.t_s, speed)
        assert abs(ap.state.yaw_rate_rad_s) <= math.radians(limits.max_yaw_rate_dps) * (1 + 1e-9), ap.t_s
        if ap.phase not in ("takeoff", "landing"):
            assert abs(d) <= slope * math.hypot(n, e) * (1 + 1e-9) + 1e-12, (ap.t_s, ap.phase, n, e, d)
        dv = math.dist(before.vel_ned_mps, ap.state.vel_ned_mps)
        assert dv <= limits.max_accel_mps2 * ap.dt_s * (1 + 1e-6), (ap.t_s, dv)
        assert all(math.isfinite(v) for v in (*ap.state.pos_ned_m, n, e, d, ap.state.yaw_rad))
        if stop is not None and stop(ap):
            break
    return out


async def connect_mavsdk(port: int) -> tuple[Any, Any]:
    """A MAVSDK ground station on ``udpin`` at ``port`` and the autopilot it found (within 5 s)."""
    from mavsdk.asyncio import ComponentType, Configuration, Mavsdk

    mv = Mavsdk(Configuration.create_with_component_type(ComponentType.GROUND_STATION))
    await mv.add_any_connection(f"udpin://127.0.0.1:{port}")
    drone = await mv.first_autopilot(timeout_s=5.0)  # the acceptance bound, as MAVSDK's own timeout
    assert drone is not None, "MAVSDK did not find the autopilot within 5 s"
    return mv, drone


async def wait_for(stream: Any, predicate: Any, timeout_s: float = 30.0) -> Any:
    """The first value of an async stream that satisfies ``predicate`` (``TimeoutError`` after ``timeout_s``)."""

    async def wait() -> Any:
        async for value in stream:
            if predicate(value):
                return value
        return None

    return await asyncio.wait_for(wait(), timeout_s)
