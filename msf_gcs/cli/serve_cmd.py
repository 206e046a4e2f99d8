"""``msf-gcs serve [--http HOST:PORT] [--db URL] [--vehicle URL]... [--scenario FILE] [--workers N] [--sim FILE]
[--gcs URL]... [--gcs-mission plan|pass] [--gcs-ack vehicle|planned] [--gcs-readback sparse|dense]
[--gcs-fence pass|obstacles]``.

``--gcs`` puts the MAVLink gateway (``msf_gcs.gateway``) between ground stations and the one vehicle.

Runs the REST service (uvicorn, one process) until SIGINT/SIGTERM. Settings also come from ``MSF_GCS_*`` environment
variables; options win. ``--sim FILE`` embeds the simulator on that scenario as a vehicle (and stores the scenario).
Refuses a non-loopback ``--http`` while the database has no API key (``msf-gcs keys create``).
"""

from __future__ import annotations

import argparse
from typing import Any

from pydantic import ValidationError

from msf_gcs.cli.common import fail

__all__ = ["build_settings", "register"]


def register(sub: Any) -> None:
    parser = sub.add_parser("serve", help="run the REST service (plans, missions, flights, browser view)")
    parser.add_argument("--http", help="HOST:PORT to listen on (default 127.0.0.1:8000)")
    parser.add_argument("--db", help="database URL (default sqlite:///msf-gcs.db; postgresql://... works too)")
    parser.add_argument("--vehicle", action="append", default=None, metavar="URL", help="vehicle link, repeatable")
    parser.add_argument("--scenario", help="scenario file stored at start")
    parser.add_argument("--workers", type=int, help="planning worker processes (default 2)")
    parser.add_argument("--queue-bound", type=int, help="plans waiting beyond the workers before 503 (default 32)")
    parser.add_argument("--plan-budget-s", type=float, help="planning budget; longer ends budget_exhausted (8)")
    parser.add_argument("--max-lattice-nodes", type=int, help="largest planning lattice accepted (default 2000000)")
    parser.add_argument("--sim", metavar="SCENARIO", help="embed the simulator on this scenario as a vehicle")
    parser.add_argument("--speedup", type=float, default=1.0, help="embedded simulator speedup (default 1)")
    parser.add_argument(
        "--gcs", action="append", default=None, metavar="URL",
        help="MAVLink gateway endpoint for ground stations (udpin:/udpout:/tcpin:HOST:PORT[?key=HEX64]), repeatable",
    )  # fmt: skip
    parser.add_argument("--gcs-mission", choices=("plan", "pass"), help="plan GCS mission uploads (default) or route")
    parser.add_argument("--gcs-ack", choices=("vehicle", "planned"), help="GCS final ACK: the vehicle's (default)")
    parser.add_argument("--gcs-readback", choices=("sparse", "dense"), help="GCS download: what it uploaded (default)")
    parser.add_argument(
        "--gcs-fence", choices=("pass", "obstacles"),
        help="plan GCS missions around the vehicle's exclusion fence (obstacles), or leave it to the vehicle (default)",
    )  # fmt: skip
    parser.set_defaults(handler=run)


def build_settings(args: argparse.Namespace, extra_vehicles: tuple[str, ...] = ()) -> Any:
    """Settings from the environment, overridden by the options given; raises ``ValueError`` naming the option."""
    from msf_gcs.settings import Settings

    given: dict[str, Any] = {}
    for option, name in (
        ("http", "http"),
        ("db", "db_url"),
        ("scenario", "scenario"),
        ("workers", "workers"),
        ("queue_bound", "queue_bound"),
        ("gcs_mission", "gcs_mission"),
        ("gcs_ack", "gcs_ack"),
        ("gcs_readback", "gcs_readback"),
        ("gcs_fence", "gcs_fence"),
        ("plan_budget_s", "plan_budget_s"),
        ("max_lattice_nodes", "max_lattice_nodes"),
    ):
        value = getattr(args, option)
        if value is not None:
            given[name] = value
    vehicles = tuple(args.vehicle or ()) + extra_vehicles
    if vehicles:
        given["vehicles"] = vehicles
    if args.gcs:
        given["gcs"] = tuple(args.gcs)
    if extra_vehicles:
        given["link_time_scale"] = min(1.0, 1.0 / args.speedup)
    try:
        settings = Settings(**given)
    except ValidationError as error:
        first = error.errors()[0]
        name = str(first["loc"][0]) if first["loc"] else "settings"
        option = {"db_url": "db", "queue_bound": "queue-bound"}.get(name, name).replace("_", "-")
        raise ValueError(f"--{option}: {first['msg']}") from None
    check_gateway(settings)
    return settings


def check_gateway(settings: Any) -> None:
    """``--gcs`` needs one vehicle (the gateway routes to it) and, to plan, a scenario; ValueError naming the option."""
    from msf_gcs.gateway import parse_endpoint

    if not settings.gcs:
        return
    for option, urls in (("--gcs", settings.gcs), ("--vehicle", settings.vehicles)):
        for url in urls:
            try:
                parse_endpoint(url)
            except ValueError as error:
                raise ValueError(f"{option}: {error}") from None
    if len(settings.vehicles) != 1:
        raise ValueError(f"--gcs: the gateway serves exactly one --vehicle, got {len(settings.vehicles)}")
    if settings.gcs_mission == "plan" and not settings.scenario:
        raise ValueError("--gcs: planning GCS missions needs --scenario (or --gcs-mission pass)")


def _keys_configured(db_url: str) -> int:
    from msf_gcs.store import Store, migrate, open_engine

    engine = open_engine(db_url)
    try:
        migrate(engine)
        return Store(engine).active_key_count()
    finally:
        engine.dispose()


def run(args: argparse.Namespace) -> int:
    import asyncio
    import contextlib
    import signal

    import uvicorn

    from msf_gcs.api import create_app
    from msf_gcs.api.server import KEEP_ALIVE_S
    from msf_gcs.embedded_sim import EmbeddedSim
    from msf_gcs.settings import is_loopback

    if not 0.01 <= args.speedup <= 100:
        fail(f"--speedup: must be in [0.01, 100], got {args.speedup:g}")
        return 2
    with contextlib.ExitStack() as stack:
        extra: tuple[str, ...] = ()
        try:
            if args.sim:
                sim = stack.enter_context(EmbeddedSim(args.sim, speedup=args.speedup))
                extra = (sim.vehicle_url,)
                if args.scenario is None:
                    args.scenario = args.sim
            settings = build_settings(args, extra)
            keys = _keys_configured(settings.db_url)
        except (ValueError, OSError) as error:
            fail(str(error))
            return 2
        except Exception as error:  # the database refused (SQLAlchemy's OperationalError and friends)
            fail(
                f"--db: cannot open {settings.db_url if 'settings' in locals() else args.db!r}: {error}".splitlines()[0]
            )
            return 2
        if keys == 0 and not is_loopback(settings.http_host):
            fail(
                f"--http {settings.http}: not a loopback address and no API key exists; run 'msf-gcs keys create' first"
            )
            return 2
        app = create_app(settings)
        print(
            f"msf-gcs serve: starting on {settings.http}, database {settings.db_url}, "
            f"{len(settings.vehicles)} vehicle link(s), API keys {'required' if keys else 'off (loopback only)'}",
            flush=True,
        )
        config = uvicorn.Config(
            app,
            host=settings.http_host,
            port=settings.http_port,
            log_level="warning",
            timeout_keep_alive=KEEP_ALIVE_S,
            limit_concurrency=200,
            lifespan="on",
        )
        # uvicorn handles SIGINT/SIGTERM while it serves (graceful shutdown: the lifespan stops everything in
        # reverse), then re-raises the signal into the handlers it found: ours only note it, so the exit is clean.
        previous = {sig: signal.signal(sig, lambda *_: None) for sig in (signal.SIGINT, signal.SIGTERM)}
        try:
            # uvicorn's "auto" choices: uvloop for the event loop and httptools for HTTP/1.1 when installed (they
            # are dependencies), else asyncio's loop and h11; measured on POST /v1/plans in
            # benchmarks/results/serve-latency/README.md
            with asyncio.Runner(loop_factory=config.get_loop_factory()) as runner:
                runner.run(_serve(uvicorn.Server(config), settings.public_url))
        finally:
            for sig, handler in previous.items():
                signal.signal(sig, handler)
    print("msf-gcs serve: stopped", flush=True)
    return 0


async def _serve(server: Any, public_url: str | None) -> None:
    """Run uvicorn (it turns SIGINT/SIGTERM into the lifespan's shutdown) and say where it listens once ready."""
    import asyncio

    task = asyncio.create_task(server.serve())
    while not server.started and not task.done():
        await asyncio.sleep(0.05)
    if server.started:
        import gc

        # what start-up made lives as long as the process: keep it out of the collector's full passes (with the
        # libraries loaded, ~250k objects: a full collection measured 370 ms on the loaded 2-core machine, a stall
        # of the event loop and of every request in flight)
        gc.freeze()
        host, port = server.servers[0].sockets[0].getsockname()[:2]
        base = public_url or f"http://{host}:{port}"
        print(f"msf-gcs serve: ready at {base} (docs {base}/docs, views {base}/view/plans/ID)", flush=True)
    await task
