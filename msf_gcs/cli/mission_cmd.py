"""``msf-gcs mission upload|download|clear``: a plan's mission to and from a vehicle over MAVLink.

``upload PLAN.json --vehicle URL`` waits for the vehicle, uploads, downloads the mission back and compares it: exit 0
only when the vehicle accepted and the read-back matches. ``URL`` is a pymavlink connection string such as
``udpin:0.0.0.0:14550`` (the vehicle talks first, as PX4 SITL does), ``udpout:HOST:PORT``, ``tcp:HOST:PORT`` or a
serial device. Exit codes: 0 success, 2 invalid input, 1 link or vehicle failures.
"""

from __future__ import annotations

import argparse
import asyncio
import json
import math
import sys
import time
from collections.abc import Awaitable, Callable
from pathlib import Path
from typing import Any

from msf_gcs.cli.common import fail
from msf_gcs.mission_json import mission_document
from vehicle_link import (
    LinkConfig,
    LinkError,
    MavutilTransport,
    MissionItem,
    MissionOptions,
    Plan,
    PlanFileError,
    TransferStats,
    TransferTimings,
    VehicleLink,
    load_plan,
    plan_to_mission,
)

__all__ = ["add_mission_options", "mission_options", "read_mission", "register"]

_OK, _FAILED, _INVALID = 0, 1, 2
_COMMAND_NAMES = {16: "WAYPOINT", 21: "LAND", 22: "TAKEOFF", 178: "DO_CHANGE_SPEED"}


def add_mission_options(parser: argparse.ArgumentParser) -> None:
    """The plan -> mission options shared with ``msf-gcs export``."""
    parser.add_argument("--acceptance-radius-m", type=float, default=None, help="default: vehicle.safety_margin_m")
    parser.add_argument("--no-speed-item", action="store_true", help="leave out the DO_CHANGE_SPEED item")
    parser.add_argument("--land", action="store_true", help="end with NAV_LAND below the last point")
    parser.add_argument("--force", action="store_true", help="accept a plan that is not exact or has violations")


def read_mission(args: argparse.Namespace) -> tuple[Plan, list[MissionItem]] | None:
    """The plan and its mission, or None after reporting the problem (bad file, unflyable plan) in one line."""
    try:
        plan = load_plan(args.plan)
        items = plan_to_mission(plan, mission_options(args))
    except (PlanFileError, ValueError) as error:
        fail(str(error))
        return None
    reason = plan.unflyable_reason()
    if reason is not None and not args.force:
        fail(f"{args.plan}: {reason} (--force to use it anyway)")
        return None
    return plan, items


def mission_options(args: argparse.Namespace) -> MissionOptions:
    return MissionOptions(
        acceptance_radius_m=args.acceptance_radius_m, speed_item=not args.no_speed_item, land_at_end=args.land
    )


def _add_link_options(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--vehicle", required=True, metavar="URL", help="e.g. udpin:0.0.0.0:14550; add ?key=HEX64 to sign the link"
    )
    parser.add_argument("--timeout-s", type=float, default=10.0, help="how long to wait for the vehicle (10 s)")
    parser.add_argument("--inactivity-s", type=float, default=5.0, help="give up a transfer after this silence")
    parser.add_argument("--system-id", type=int, default=246, help="our MAVLink system id (246)")


def register(sub: Any) -> None:
    parser = sub.add_parser("mission", help="upload, download or clear a vehicle's mission over MAVLink")
    actions = parser.add_subparsers(dest="action", required=True, parser_class=type(parser))
    upload = actions.add_parser("upload", help="upload a plan's mission, then read it back and compare")
    upload.add_argument("plan", help="msf-plan/1 JSON file")
    _add_link_options(upload)
    add_mission_options(upload)
    upload.set_defaults(handler=run_upload)
    download = actions.add_parser("download", help="download the vehicle's mission")
    _add_link_options(download)
    download.add_argument("--out", metavar="FILE.json", help="write the items as JSON (default: print them)")
    download.set_defaults(handler=run_download)
    clear = actions.add_parser("clear", help="clear the vehicle's mission")
    _add_link_options(clear)
    clear.set_defaults(handler=run_clear)


def _progress(label: str) -> Callable[[TransferStats], None] | None:
    if not sys.stderr.isatty():
        return None
    shown_s = [0.0]

    def show(stats: TransferStats) -> None:
        now = time.monotonic()
        if stats.finished_s is None and now - shown_s[0] < 0.1:
            return  # at most 10 updates a second
        shown_s[0] = now
        sys.stderr.write(f"\r{label} {stats.done}/{stats.total} (resends {stats.resends})")
        if stats.finished_s is not None:
            sys.stderr.write("\n")
        sys.stderr.flush()

    return show


def _with_link(args: argparse.Namespace, job: Callable[[VehicleLink], Awaitable[int]]) -> int:
    """Open the link, wait for the vehicle, run ``job``; every failure becomes one line and an exit code."""
    if not (math.isfinite(args.timeout_s) and args.timeout_s > 0):
        fail(f"--timeout-s: must be > 0, got {args.timeout_s}")
        return _INVALID
    try:
        config = LinkConfig(
            system_id=args.system_id, transfer=TransferTimings(retry_s=0.5, inactivity_timeout_s=args.inactivity_s)
        )
    except ValueError as error:
        fail(f"invalid link option: {error}")
        return _INVALID

    async def main() -> int:
        transport = MavutilTransport(args.vehicle, system_id=config.system_id, component_id=config.component_id)
        async with VehicleLink(transport, config) as link:
            await link.wait_vehicle(timeout_s=args.timeout_s)
            return await job(link)

    try:
        return asyncio.run(main())
    except LinkError as error:
        fail(f"{args.vehicle}: {error}")
        return _FAILED
    except (OSError, ValueError) as error:
        fail(f"--vehicle {args.vehicle}: cannot open: {error}")
        return _INVALID


def _describe(item: MissionItem) -> str:
    name = _COMMAND_NAMES.get(item.command, str(item.command))
    return (
        f"{item.seq:5d} {name:<16} frame {item.frame} lat {item.x_dege7 / 1e7:.7f} lon {item.y_dege7 / 1e7:.7f} "
        f"alt {item.z_m:.2f} m p1 {item.param1:g} p2 {item.param2:g}"
    )


def run_upload(args: argparse.Namespace) -> int:
    loaded = read_mission(args)
    if loaded is None:
        return _INVALID
    _plan, items = loaded

    async def job(link: VehicleLink) -> int:
        started = time.monotonic()
        stats = await link.upload_mission(items, progress=_progress("upload"))
        uploaded_s = time.monotonic() - started
        back = await link.download_mission(progress=_progress("verify"))
        if len(back) != len(items) or not all(a.same_content(b) for a, b in zip(items, back, strict=True)):
            first = next(
                (i for i, (a, b) in enumerate(zip(items, back, strict=False)) if not a.same_content(b)), len(back)
            )
            fail(
                f"read-back differs from the upload (sent {len(items)}, read {len(back)}, first difference at {first})"
            )
            return _FAILED
        print(
            f"uploaded {len(items)} items to system {link.peer.target_system} in {uploaded_s:.2f} s "
            f"(retries {stats.resends}, repeated requests {stats.duplicates_received}); read back: identical"
        )
        return _OK

    return _with_link(args, job)


def run_download(args: argparse.Namespace) -> int:
    async def job(link: VehicleLink) -> int:
        items = await link.download_mission(progress=_progress("download"))
        if args.out:
            document = mission_document(items)
            try:
                Path(args.out).write_text(json.dumps(document, indent=1, allow_nan=False) + "\n")
            except OSError as error:
                fail(f"--out {args.out}: cannot write: {error.strerror or error}")
                return _INVALID
            print(f"downloaded {len(items)} items to {args.out}")
        else:
            for item in items:
                print(_describe(item))
            print(f"downloaded {len(items)} items")
        return _OK

    return _with_link(args, job)


def run_clear(args: argparse.Namespace) -> int:
    async def job(link: VehicleLink) -> int:
        await link.clear_mission()
        left = await link.download_mission()  # an ACK alone could be a late one: check
        if left:
            fail(f"the vehicle acknowledged the clear but still holds {len(left)} items")
            return _FAILED
        print(f"cleared the mission of system {link.peer.target_system} (read back: 0 items)")
        return _OK

    return _with_link(args, job)
