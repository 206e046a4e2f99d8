"""Over real UDP with pymavlink: offboard refused before any setpoint, accepted while streaming, echoed, and
left for the failsafe mode 0.9-1.5 s (simulation time) after the last setpoint; unknown commands UNSUPPORTED."""

from __future__ import annotations

import math
import time

import pytest

from sim.modes import Mode
from sim.params import encode_param_value

from .helpers import Client, RunningSim, free_udp_port, scenario

ACCEPTED, TEMPORARILY_REJECTED, UNSUPPORTED = 0, 1, 3
POSITION_MASK = 0b0000_1101_1111_1000  # 3576: position only (ignore velocity, acceleration, yaw rate, yaw)


def _setpoint(client: Client, north: float, east: float, down: float) -> None:
    client.conn.mav.set_position_target_local_ned_send(
        0, 1, 1, 1, POSITION_MASK, north, east, down, 0, 0, 0, 0, 0, 0, 0, 0
    )


def _offboard(client: Client) -> int:
    ack = client.command(176, 1, 6, 0)
    return int(ack.result)


def _mode(msg: object) -> int:
    return int(msg.custom_mode)


@pytest.mark.timeout(90)
@pytest.mark.parametrize(("action", "expected"), [(0, Mode.HOLD), (4, Mode.LAND), (3, Mode.RTL)])
def test_offboard_refusal_acceptance_echo_and_loss_failsafe(action: int, expected: Mode) -> None:
    port = free_udp_port()
    with RunningSim(scenario(), [f"udpout:127.0.0.1:{port}"], 2.0) as sim:
        client = Client(port)
        try:
            client.recv("HEARTBEAT")
            # INT32 parameters travel bytewise (as PX4 encodes them)
            client.conn.mav.param_set_send(1, 1, b"COM_OBL_RC_ACT", encode_param_value(action, 6), 6)
            echo = client.recv("PARAM_VALUE", condition=lambda m: m.param_id == "COM_OBL_RC_ACT")
            assert echo.param_value == encode_param_value(action, 6)
            assert client.command(31010).result == UNSUPPORTED
            assert _offboard(client) == TEMPORARILY_REJECTED  # no setpoint yet
            assert client.command(400, 1).result == ACCEPTED
            assert client.command(22, *([math.nan] * 7)).result == ACCEPTED
            client.recv("EXTENDED_SYS_STATE", timeout_s=20, condition=lambda m: m.landed_state == 2)
            for _ in range(5):
                _setpoint(client, 1.0, 0.5, -3.0)
                time.sleep(0.02)
            assert _offboard(client) == ACCEPTED
            client.recv("HEARTBEAT", condition=lambda m: _mode(m) == Mode.OFFBOARD.custom_mode)
            target = client.recv("POSITION_TARGET_LOCAL_NED")
            assert (target.x, target.y, target.z, target.type_mask) == pytest.approx((1.0, 0.5, -3.0, POSITION_MASK))
            for _ in range(40):  # stream at ~20 Hz wall (10 Hz simulation time at speedup 2)
                _setpoint(client, 1.0, 0.5, -3.0)
                time.sleep(0.05)
            with sim.lock:
                last_setpoint_s = sim.autopilot.setpoint.received_s
            assert sim.autopilot.mode == Mode.OFFBOARD
            heartbeat = client.recv(
                "HEARTBEAT", timeout_s=10, condition=lambda m: _mode(m) != Mode.OFFBOARD.custom_mode
            )
            assert _mode(heartbeat) == expected.custom_mode
            seen_after_s = client.last_boot_ms / 1000.0 - last_setpoint_s
            # as a client sees it: telemetry timestamps are whole milliseconds, so allow 10 ms below 0.9 s
            assert 0.89 <= seen_after_s <= 1.6
            with sim.lock:  # the tick that sent the heartbeat has finished logging
                failsafe = [e for e in sim.history if e["event"] == "failsafe"]
            assert len(failsafe) == 1 and failsafe[0]["action"] == expected.name
            assert 0.9 <= failsafe[0]["t"] - last_setpoint_s <= 1.5
        finally:
            client.close()


@pytest.mark.timeout(60)
def test_two_links_each_see_all_telemetry_and_commands_answer_the_sender() -> None:
    gcs_port, api_port = free_udp_port(), free_udp_port()
    urls = [f"udpout:127.0.0.1:{gcs_port}", f"udpout:127.0.0.1:{api_port}"]
    with RunningSim(scenario(), urls, 4.0):
        gcs, api = Client(gcs_port, 255, 190), Client(api_port, 245, 191)
        try:
            for client in (gcs, api):
                for kind in ("HEARTBEAT", "SYS_STATUS", "GLOBAL_POSITION_INT", "HOME_POSITION", "EXTENDED_SYS_STATE"):
                    client.recv(kind)
            ack = api.command(520)
            assert ack.result == ACCEPTED and ack.target_system == 245 and ack.target_component == 191
            version = api.recv("AUTOPILOT_VERSION")
            assert version.capabilities & (4 | 8 | 128 | 8192) == 4 | 8 | 128 | 8192 and version.uid != 0
        finally:
            gcs.close()
            api.close()
