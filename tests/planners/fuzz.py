"""Hostile but well-formed scenarios, and a child process that reads and plans them (issue 13).

``hostile_scenarios()`` draws ``msf-scenario/1`` documents that are valid JSON: extreme finite floats (1e308,
5e-324, -0.0), huge and tiny extents and resolutions, zero-size and inverted shapes, obstacles covering the start
or the goal, thousands of obstacles, extreme vehicle limits. About half get past ``load_scenario``.

``FuzzWorker`` keeps one long-lived child (``python -m tests.planners.fuzz``) that runs ``load_scenario`` and
``plan`` on each case it is sent, with a wall-clock budget, and answers one JSON line: a ``PlanStatus`` value,
``refused`` (a ``ValueError``, whose one-line message must start with the field path) or ``exception`` (any other
exception: a bug). A child that dies is a ``crash`` (with its signal), one that does not answer in time a
``hang``; either way it is restarted for the next case. The child's address space is capped, so memory
exhaustion shows as a ``MemoryError`` (an ``exception``) instead of taking the host.
"""

from __future__ import annotations

import contextlib
import json
import os
import random
import re
import resource
import select
import signal
import subprocess
import sys
import time
from dataclasses import dataclass
from typing import Any

from hypothesis import strategies as st

__all__ = ["FIELD_MESSAGE", "FuzzWorker", "Outcome", "expand", "hostile_scenarios"]

FIELD_MESSAGE = re.compile(r"^(scenario|[a-z_]+(\[\d+\])*(\.[a-z_]+(\[\d+\])*)*): \S")
"""A refusal's message: the field's path (``obstacles[3].max[0]``), a colon, the problem; one line."""

REPO = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
BUDGET_S = 2.0
ADDRESS_SPACE_BYTES = 8 * 1024**3

_EXTREME = [0.0, -0.0, 5e-324, -5e-324, 1e-300, 1e-9, 1e-3, 0.5, 1.0, 1e6, -1e6, 1e6 + 1, 1e12, -1e12, 1e308, -1e308]
_finite = st.floats(allow_nan=False, allow_infinity=False)
_number = st.one_of(st.sampled_from(_EXTREME), _finite, st.integers(-(10**20), 10**20))


def _between(draw: st.DrawFn, low: float, high: float) -> float:
    """A point of ``[low, high]`` (mostly), or an extreme value."""
    if draw(st.integers(0, 9)) == 9:  # hypothesis favours small integers: 9 is the rare branch
        return float(draw(_number))
    t = draw(st.sampled_from([0.0, 1.0, 0.5, 0.25, 0.75, 1e-9, 1 - 1e-9]) | st.floats(0.0, 1.0))
    return low + t * (high - low)


@st.composite
def _vec3_in(draw: st.DrawFn, low: list[float], high: list[float]) -> list[float]:
    return [_between(draw, low[k], high[k]) for k in range(3)]


@st.composite
def _obstacle(draw: st.DrawFn, low: list[float], high: list[float], near: list[list[float]]) -> dict[str, Any]:
    kind = draw(st.sampled_from(["box", "cylinder", "sphere"]))
    anchor = draw(st.sampled_from(near)) if near and draw(st.booleans()) else draw(_vec3_in(low, high))
    if draw(st.integers(0, 9)) < 8:
        size = draw(st.sampled_from([1.0, 0.0, 5e-324, 1e-9, 0.1, 3.0, 10.0]))
    else:
        size = draw(st.sampled_from([1e3, 1e6, 1e308]) | _finite.map(abs))
    if kind == "box":
        lo = [anchor[k] - draw(st.sampled_from([0.0, size, size / 2])) for k in range(3)]
        hi = [anchor[k] + draw(st.sampled_from([0.0, size, size / 2])) for k in range(3)]
        if draw(st.integers(0, 9)) == 9:
            lo[draw(st.integers(0, 2))] = draw(_number)
        return {"type": "box", "min": lo, "max": hi}
    if kind == "cylinder":
        z0 = anchor[2] - draw(st.sampled_from([0.0, size]))
        return {"type": "cylinder", "center": anchor[:2], "radius": size, "z_min": z0, "z_max": anchor[2] + size}
    return {"type": "sphere", "center": anchor, "radius": size}


def _many_boxes(seed: int, count: int, size: float, low: list[float], high: list[float]) -> list[dict[str, Any]]:
    """``count`` boxes of edge ``size`` scattered through the bounds (drawn as a seed, so a case prints short)."""
    rng = random.Random(seed)
    boxes = []
    for _ in range(count):
        p = [rng.uniform(low[k], high[k]) for k in range(3)]
        boxes.append({"type": "box", "min": p, "max": [v + size for v in p]})
    return boxes


def expand(doc: dict[str, Any]) -> dict[str, Any]:
    """The scenario document of a drawn case (``obstacles`` may be ``{"many_boxes": [seed, count, size]}``)."""
    many = doc.get("obstacles")
    if not isinstance(many, dict):
        return doc
    seed, count, size = many["many_boxes"]
    bounds = doc["bounds"]
    return {**doc, "obstacles": _many_boxes(seed, count, size, bounds["min"], bounds["max"])}


@st.composite
def hostile_scenarios(draw: st.DrawFn, frame: str = "sane") -> dict[str, Any]:
    """One hostile ``msf-scenario/1`` case (a JSON-ready dict, every number finite; ``expand`` makes it a
    document). ``frame="sane"``: bounds of a few metres to 200 m near the origin or near +-1e6 m, so most cases
    reach the planner; ``"extreme"``: any finite origin and extents from 5e-324 m to 1e308 m."""
    if frame == "sane":  # so that most cases get as far as the planner
        origin = [float(draw(st.sampled_from([0.0, -50.0, 123.456, -1e6, 1e6 - 300.0]))) for _ in range(3)]
        extent = [float(draw(st.sampled_from([8.0, 10.0, 20.0, 30.0, 60.0, 4.0, 200.0]))) for _ in range(3)]
    else:
        origin = [
            float(draw(_finite if draw(st.integers(0, 9)) == 9 else st.sampled_from([0.0, -1e6, 1e6, -5e5, 123.456])))
            for _ in range(3)
        ]
        extent = [
            float(draw(st.sampled_from([5e-324, 1e-9, 1e-3, 1.0, 10.0, 20.0, 100.0, 1e3, 1e5, 2e6, 1e308])))
            for _ in range(3)
        ]
    low = origin
    high = [origin[k] + extent[k] for k in range(3)]
    smallest = min(extent)
    branch = draw(st.integers(0, 9))
    if branch < 7:
        resolution = smallest / draw(st.sampled_from([4.0, 2.0, 1.0, 10.0, 20.0, 100.0, 1e3, 1e4, 1e6]))
    elif branch < 9:
        resolution = draw(st.sampled_from([5e-324, 1e-6, 1e-3, 0.25, 0.5, 1.0, 1e6, 1e308]))
    else:
        resolution = draw(_finite)
    start = draw(_vec3_in(low, high))
    goal = draw(_vec3_in(low, high))
    doc: dict[str, Any] = {
        "format": "msf-scenario/1",
        "name": "hostile",
        "bounds": {"min": low, "max": high},
        "resolution_m": resolution,
        "start": start,
        "goal": goal,
        "home": {"lat_deg": 47.0, "lon_deg": 8.0},
    }
    if draw(st.booleans()):
        doc["vehicle"] = draw(
            st.fixed_dictionaries(
                {},
                optional={
                    "radius_m": st.sampled_from([0.0, 5e-324, 0.3, 10.0, 1e6, 1e308]),
                    "safety_margin_m": st.sampled_from([0.0, 0.2, 1e5]),
                    "max_pitch_deg": st.sampled_from([5e-324, 1e-9, 0.1, 10.0, 45.0, 90.0]),
                    "max_turn_deg": st.sampled_from([5e-324, 1e-9, 1.0, 45.0, 180.0]),
                },
            )
        )
    if draw(st.integers(0, 9)) == 9:
        recipe = [draw(st.integers(0, 2**32 - 1)), draw(st.sampled_from([1000, 2500, 4000])), 0.0]
        recipe[2] = draw(st.sampled_from([0.0, 0.2, 1.0]))
        doc["obstacles"] = {"many_boxes": recipe}
    else:
        doc["obstacles"] = draw(st.lists(_obstacle(low, high, [start, goal]), max_size=12))
    return doc


@dataclass(frozen=True)
class Outcome:
    """What one case came to: ``kind`` is a PlanStatus value, ``refused``, ``exception``, ``crash`` or ``hang``."""

    kind: str
    detail: str = ""
    seconds: float = 0.0

    @property
    def failed(self) -> bool:
        """A crash, a hang, an exception that is not a refusal, or a refusal without a one-line field message."""
        if self.kind in ("crash", "hang", "exception"):
            return True
        return self.kind == "refused" and (FIELD_MESSAGE.match(self.detail) is None or "\n" in self.detail)


_EOF = object()


def _cap_memory() -> None:
    resource.setrlimit(resource.RLIMIT_AS, (ADDRESS_SPACE_BYTES, ADDRESS_SPACE_BYTES))


class FuzzWorker:
    """One long-lived child that plans the cases it is sent; restarted after a crash or a hang."""

    def __init__(self, *, timeout_s: float = 60.0, env: dict[str, str] | None = None) -> None:
        self.timeout_s = timeout_s
        self.env = {**os.environ, **(env or {})}
        self.restarts = 0
        self._child: subprocess.Popen[str] | None = None

    def _start(self) -> subprocess.Popen[str]:
        child = subprocess.Popen(
            [sys.executable, "-m", "tests.planners.fuzz"],
            stdin=subprocess.PIPE,
            stdout=subprocess.PIPE,
            stderr=subprocess.DEVNULL,
            text=True,
            env=self.env,
            cwd=REPO,
            preexec_fn=_cap_memory,
        )
        ready = self._read(child, 1800.0)  # the child loads (or compiles, perhaps with bounds checks) the kernels
        if ready != {"ready": True}:
            raise RuntimeError(f"fuzz worker did not start: {ready!r}")
        return child

    @staticmethod
    def _read(child: subprocess.Popen[str], timeout_s: float) -> Any:
        """The child's next answer; ``_EOF`` when it closed its output (died), ``None`` after ``timeout_s``."""
        assert child.stdout is not None
        readable, _, _ = select.select([child.stdout], [], [], timeout_s)
        if not readable:
            return None
        line = child.stdout.readline()
        return json.loads(line) if line else _EOF

    def run(self, doc: dict[str, Any], planner: str = "msf-mtpo", **limits: Any) -> Outcome:
        """Plan one case in the child; ``limits`` are ``plan`` keywords (``max_lattice_nodes``, ...)."""
        return self.send({"doc": expand(doc), "planner": planner, "limits": limits})

    def send(self, case: dict[str, Any]) -> Outcome:
        if self._child is None or self._child.poll() is not None:
            self._child = self._start()
        child = self._child
        assert child.stdin is not None
        begun = time.monotonic()
        try:
            child.stdin.write(json.dumps(case) + "\n")
            child.stdin.flush()
        except BrokenPipeError:
            pass
        answer = self._read(child, self.timeout_s)
        seconds = time.monotonic() - begun
        if answer is None or answer is _EOF:
            hung = answer is None
            if hung:
                child.kill()
            code = child.wait()
            self._drop(child)
            if hung:
                return Outcome("hang", f"no answer in {self.timeout_s:g} s", seconds)
            name = signal.Signals(-code).name if code < 0 else f"exit {code}"
            return Outcome("crash", name, seconds)
        return Outcome(str(answer["kind"]), str(answer.get("detail", "")), seconds)

    def _drop(self, child: subprocess.Popen[str]) -> None:
        for stream in (child.stdin, child.stdout):
            if stream is not None:
                with contextlib.suppress(BrokenPipeError):
                    stream.close()
        self._child = None
        self.restarts += 1

    def close(self) -> None:
        child = self._child
        if child is None:
            return
        if child.poll() is None:
            assert child.stdin is not None
            child.stdin.close()
            try:
                child.wait(10)
            except subprocess.TimeoutExpired:
                child.kill()
                child.wait()
        self._drop(child)
        self.restarts -= 1


def _serve() -> None:
    """The child: warm the kernels, then answer one JSON line per case line on stdin."""
    from planners import load_scenario, plan
    from planners.pipeline import PIPELINES

    warm = {
        "format": "msf-scenario/1",
        "bounds": {"min": [0, 0, 0], "max": [8, 8, 4]},
        "start": [1, 1, 1],
        "goal": [7, 7, 3],
        "home": {"lat_deg": 47.0, "lon_deg": 8.0},
        "obstacles": [{"type": "box", "min": [3, 3, 0], "max": [5, 5, 4]}],
    }
    for name in PIPELINES:
        plan(load_scenario(warm), name)
    print(json.dumps({"ready": True}), flush=True)
    for line in sys.stdin:
        case = json.loads(line)
        if "signal" in case:  # the harness's own test: a child that dies must be reported as a crash
            os.kill(os.getpid(), int(case["signal"]))
        try:
            scenario = load_scenario(case["doc"])
            result = plan(scenario, case["planner"], budget_s=BUDGET_S, **case.get("limits", {}))
            stages = {k: v for k, v in result.timing_ms.items() if k != "total"}
            slowest = max(stages, key=stages.__getitem__) if stages else "none"
            answer = {"kind": result.status.value, "detail": f"{slowest} {stages.get(slowest, 0.0):.0f} ms"}
        except ValueError as error:
            answer = {"kind": "refused", "detail": str(error)}
        except Exception as error:
            answer = {"kind": "exception", "detail": f"{type(error).__name__}: {error}"}
        print(json.dumps(answer), flush=True)


if __name__ == "__main__":
    _serve()
