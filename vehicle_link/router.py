"""A sans-I/O MAVLink router: which channels a received frame goes to, byte for byte.

Rules (mavlink-router's ``Endpoint::accept_msg`` and the MAVLink routing guide,
https://mavlink.io/en/guide/routing.html; numbered as in ``../shared/design/service.md`` 1.2):

* P1 a frame never goes back to the channel it came from, nor to a channel where its sender lives or to another
  link of the same group (loop guard);
* P2 a broadcast (target system 0, or a message without target) goes to every other channel;
* P3 a frame addressed to ``S/C`` goes only to channels where ``S/C`` was seen (``S/0``: where system ``S`` was
  seen); before the target has sent anything it goes nowhere and is counted as ``unroutable``;
* P4 the bytes are never changed (signed frames stay valid);
* P5 a frame of a message id this dialect does not know is forwarded as a broadcast (its CRC cannot be checked);
* P6 a sender address belongs to one channel (or one ``group`` of parallel links): the same address on a second
  channel while the first still uses it is an address conflict, reported once, and dropped there;
* P7 an identical frame (same bytes: sender, sequence and payload) seen again within ``dedup_window_s`` (below
  1 s, the period of a 1 Hz HEARTBEAT) is a copy from a second path and dropped;
* P8 per-channel filters by message id, in and out.

Plus, for a ground service between vehicles and ground stations (channel :class:`Role`):

* a frame from a GCS channel whose sender claims the system id of a vehicle (an autopilot heartbeat seen on a
  vehicle channel) is dropped and reported (spoofing);
* routes expire after ``route_expiry_s`` without a frame from that address, and all routes of a system are
  forgotten when its ``SYSTEM_TIME.time_boot_ms`` goes backwards (a reboot);
* :class:`Divert` rules send matching frames to one service channel instead of the channels of some roles (the
  mission broker takes the mission protocol a GCS addresses to the autopilot);
* signing per channel (``ChannelOptions.key``): a keyed channel accepts only frames signed with its key and gets
  every frame signed with it (the one exception to P4: a signature is per link, so it is made for that link).

``on_frame(channel, raw, now_s) -> [(channel, raw)]``: time is an argument, nothing here touches a socket.
"""

from __future__ import annotations

import enum
import logging
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass, field

from vehicle_link.frames import Frame, FrameSplitter, parse_frame, sign_frame, signature_stamp, signature_valid

__all__ = ["ChannelCounters", "ChannelOptions", "Divert", "Role", "Router", "RouterConfig", "RouterEvent"]

_log = logging.getLogger(__name__)

HEARTBEAT = 0
SYSTEM_TIME = 2
_MAV_TYPE_GCS = 6
_MAV_AUTOPILOT_INVALID = 8

Address = tuple[int, int]
Output = tuple[str, bytes]


class Role(enum.Enum):
    """What is behind a channel."""

    VEHICLE = "vehicle"
    GCS = "gcs"
    SERVICE = "service"


@dataclass(frozen=True, kw_only=True)
class ChannelOptions:
    """How the router treats one channel.

    ``group``: channels of one group are parallel links to the same systems (no address conflict between them).
    ``learn``: record the addresses the channel sends from (False for a service that answers in another
    system's name, such as the mission broker speaking as the autopilot to GCSs).
    ``routed``: receive frames by the routing rules (False: only what a :class:`Divert` sends it).
    ``block_in`` / ``block_out``: message ids dropped from / towards this channel (P8).
    ``key``: a 32-byte MAVLink 2 signing key: frames from this channel must carry a valid signature with a
    timestamp newer than the last of their stream (else dropped, counted ``unsigned``); frames towards it are
    signed with ``link_id`` (kept as they are when already signed with this key; MAVLink 1 frames and unknown
    message ids cannot be signed and are dropped, counted ``filtered``)."""

    role: Role
    group: str | None = None
    learn: bool = True
    routed: bool = True
    block_in: frozenset[int] = frozenset()
    block_out: frozenset[int] = frozenset()
    key: bytes | None = None
    link_id: int = 0

    def __post_init__(self) -> None:
        if self.key is not None and len(self.key) != 32:
            raise ValueError(f"key must be 32 bytes, got {len(self.key)}")
        if not 0 <= self.link_id <= 255:
            raise ValueError(f"link_id must be in [0, 255], got {self.link_id}")


@dataclass(frozen=True, kw_only=True)
class RouterConfig:
    """``dedup_window_s`` 0 switches duplicate suppression off; ``conflict_hold_s``: an address moves to another
    channel once its first channel has been silent from it this long (a GCS that restarted on a new port).
    ``signing_offset_s``: seconds to add to ``now_s`` for the time since 2015-01-01 UTC (the signing clock); the
    composition root sets it from the wall clock, the router never reads one."""

    dedup_window_s: float = 0.5
    signing_offset_s: float = 0.0
    route_expiry_s: float = 30.0
    conflict_hold_s: float = 3.0
    report_interval_s: float = 10.0
    max_events: int = 1000

    def __post_init__(self) -> None:
        if not 0.0 <= self.dedup_window_s < 1.0:
            raise ValueError(f"dedup_window_s must be in [0, 1) s (below a 1 Hz heartbeat), got {self.dedup_window_s}")
        if not self.route_expiry_s > 0:
            raise ValueError(f"route_expiry_s must be > 0, got {self.route_expiry_s}")
        if not 0 <= self.conflict_hold_s < self.route_expiry_s:
            raise ValueError(f"conflict_hold_s must be in [0, route_expiry_s), got {self.conflict_hold_s}")


@dataclass
class ChannelCounters:
    """Per channel: frames received and sent, and why received frames were dropped."""

    rx: int = 0
    tx: int = 0
    rx_bytes: int = 0
    tx_bytes: int = 0
    bad: int = 0
    unroutable: int = 0
    filtered: int = 0
    duplicates: int = 0
    spoofed: int = 0
    conflicts: int = 0
    diverted: int = 0
    unsigned: int = 0


@dataclass(frozen=True, kw_only=True)
class RouterEvent:
    """Something an operator should hear about: ``kind`` is ``spoofing`` or ``address_conflict``."""

    kind: str
    channel: str
    address: Address
    detail: str
    time_s: float


@dataclass(frozen=True, kw_only=True)
class Divert:
    """Frames for which ``match(frame, source_channel, source_role)`` is true go to channel ``to`` instead of the
    channels whose role is in ``instead_of`` (the other destinations keep them)."""

    match: Callable[[Frame, str, Role], bool]
    to: str
    instead_of: frozenset[Role]


@dataclass
class _Channel:
    name: str
    options: ChannelOptions
    counters: ChannelCounters = field(default_factory=ChannelCounters)
    routes: dict[Address, float] = field(default_factory=dict)
    splitter: FrameSplitter = field(default_factory=FrameSplitter)
    stamps: dict[tuple[int, int, int], int] = field(default_factory=dict)
    last_signed: int = 0

    def has_system(self, system: int) -> bool:
        return any(address[0] == system for address in self.routes)


class Router:
    """Routes frames between named channels; see the module docstring for the rules."""

    def __init__(self, config: RouterConfig | None = None) -> None:
        self.config = config or RouterConfig()
        self._channels: dict[str, _Channel] = {}
        self._owner: dict[Address, str] = {}
        self._vehicle_systems: set[int] = set()
        self._boot_ms: dict[Address, int] = {}
        self._seen: dict[bytes, float] = {}
        self._seen_order: deque[tuple[float, bytes]] = deque()
        self._diverts: list[Divert] = []
        self._reported: dict[tuple[str, str, Address], float] = {}
        self._next_expiry_s = 0.0
        self.events: deque[RouterEvent] = deque(maxlen=self.config.max_events)

    # -- channels ----------------------------------------------------------------------------------------------

    def add_channel(self, name: str, options: ChannelOptions) -> None:
        if name in self._channels:
            raise ValueError(f"channel {name!r} exists already")
        self._channels[name] = _Channel(name=name, options=options)

    def remove_channel(self, name: str) -> None:
        """Forget a channel and the routes through it (a closed TCP client, an expired UDP peer)."""
        self._channels.pop(name, None)
        for address in [a for a, owner in self._owner.items() if owner == name]:
            del self._owner[address]

    def add_divert(self, divert: Divert) -> None:
        self._diverts.append(divert)

    @property
    def channels(self) -> list[str]:
        return list(self._channels)

    def role(self, channel: str) -> Role:
        return self._channels[channel].options.role

    def counters(self, channel: str) -> ChannelCounters:
        return self._channels[channel].counters

    def routes(self, channel: str) -> set[Address]:
        """Addresses seen on ``channel`` (and not expired)."""
        return set(self._channels[channel].routes)

    @property
    def vehicle_systems(self) -> frozenset[int]:
        """System ids of the autopilots heard on vehicle channels."""
        return frozenset(self._vehicle_systems)

    # -- frames ------------------------------------------------------------------------------------------------

    def on_bytes(self, channel: str, data: bytes, now_s: float, *, datagram: bool = False) -> list[Output]:
        """Split ``data`` (part of a stream, or one whole datagram) into frames and route each."""
        state = self._channels[channel]
        before = state.splitter.bad_frames
        out: list[Output] = []
        for frame in state.splitter.feed(data):
            out.extend(self._route(state, frame, now_s, None))
        if datagram:
            state.splitter.reset()
        state.counters.bad += state.splitter.bad_frames - before
        return out

    def on_frame(
        self, channel: str, raw: bytes, now_s: float, *, only_roles: frozenset[Role] | None = None
    ) -> list[Output]:
        """Route one frame received on ``channel``; ``only_roles`` restricts the destinations (a service channel
        sending to GCSs only). Returns (destination channel, the same bytes) pairs."""
        state = self._channels[channel]
        frame = parse_frame(bytes(raw))
        if frame is None:
            state.counters.bad += 1
            return []
        return self._route(state, frame, now_s, only_roles)

    def on_tick(self, now_s: float) -> None:
        """Expire old routes (also done from ``on_frame`` at most once a second)."""
        self._next_expiry_s = now_s + 1.0
        limit = now_s - self.config.route_expiry_s
        for state in self._channels.values():
            for address in [a for a, seen in state.routes.items() if seen < limit]:
                del state.routes[address]
                if self._owner.get(address) == state.name:
                    del self._owner[address]

    def _route(self, state: _Channel, frame: Frame, now_s: float, only_roles: frozenset[Role] | None) -> list[Output]:
        counters = state.counters
        counters.rx += 1
        counters.rx_bytes += len(frame.raw)
        if now_s >= self._next_expiry_s:
            self.on_tick(now_s)
        options = state.options
        if frame.msgid in options.block_in:
            counters.filtered += 1
            return []
        if options.key is not None and not self._signed_by(state, frame, options.key):
            counters.unsigned += 1
            return []
        address = (frame.src_system, frame.src_component)
        if options.role is Role.GCS and frame.src_system in self._vehicle_systems:
            counters.spoofed += 1
            self._report("spoofing", state.name, address, f"GCS frame claims vehicle system {address[0]}", now_s)
            return []
        if options.learn and not self._learn(state, frame, address, now_s):
            return []
        if self._duplicate(frame.raw, now_s):
            counters.duplicates += 1
            return []
        destinations, divert_to = self._destinations(state, frame, address, only_roles)
        if not destinations and divert_to is None and frame.target[0] != 0:
            counters.unroutable += 1
        if divert_to is not None:
            counters.diverted += 1
            destinations.append(divert_to)
        out: list[Output] = []
        for target in destinations:
            channel = self._channels[target]
            raw = frame.raw if channel.options.key is None else self._signed_for(channel, frame, now_s)
            if raw is None:
                channel.counters.filtered += 1
                continue
            channel.counters.tx += 1
            channel.counters.tx_bytes += len(raw)
            out.append((target, raw))
        return out

    def _signed_by(self, state: _Channel, frame: Frame, key: bytes) -> bool:
        """A valid signature with a timestamp newer than the last of its stream (link id, system, component)."""
        if not signature_valid(frame, key):
            return False
        link_id, stamp = signature_stamp(frame)
        stream = (link_id, frame.src_system, frame.src_component)
        if stamp <= state.stamps.get(stream, -1):
            return False  # a replay
        state.stamps[stream] = stamp
        return True

    def _signed_for(self, channel: _Channel, frame: Frame, now_s: float) -> bytes | None:
        key = channel.options.key
        assert key is not None
        if signature_valid(frame, key):
            return frame.raw
        stamp = max(channel.last_signed + 1, int((now_s + self.config.signing_offset_s) * 1e5))
        channel.last_signed = stamp
        return sign_frame(frame, key, channel.options.link_id, stamp)

    def _learn(self, state: _Channel, frame: Frame, address: Address, now_s: float) -> bool:
        """Record the sender's route; False when the address belongs to another channel (P6)."""
        owner_name = self._owner.get(address)
        owner = self._channels.get(owner_name) if owner_name is not None else None
        if owner is not None and owner is not state and not _same_group(owner, state):
            last = owner.routes.get(address)
            if last is not None and now_s - last < self.config.conflict_hold_s:
                state.counters.conflicts += 1
                detail = f"{address[0]}/{address[1]} already on channel {owner.name}"
                self._report("address_conflict", state.name, address, detail, now_s)
                return False
            owner.routes.pop(address, None)  # the first channel went quiet: the address moves
            owner = None
        if owner is None:
            self._owner[address] = state.name
        state.routes[address] = now_s
        if frame.msgid == HEARTBEAT and state.options.role is Role.VEHICLE and _is_autopilot(frame):
            self._vehicle_systems.add(frame.src_system)
        if frame.msgid == SYSTEM_TIME:
            self._check_reboot(address, int(frame.field("time_boot_ms")), state.name)
        return True

    def _check_reboot(self, address: Address, boot_ms: int, channel: str) -> None:
        previous = self._boot_ms.get(address)
        self._boot_ms[address] = boot_ms
        if previous is None or boot_ms >= previous:
            return
        _log.info("system %d rebooted (time_boot_ms %d -> %d): its routes are cleared", address[0], previous, boot_ms)
        for state in self._channels.values():
            for route in [
                r for r in state.routes if r[0] == address[0] and not (r == address and state.name == channel)
            ]:
                del state.routes[route]
                if self._owner.get(route) == state.name:
                    del self._owner[route]

    def _duplicate(self, raw: bytes, now_s: float) -> bool:
        window = self.config.dedup_window_s
        if window <= 0:
            return False
        order = self._seen_order
        while order and now_s - order[0][0] >= window:
            _, old = order.popleft()
            if now_s - self._seen.get(old, -1e18) >= window:
                self._seen.pop(old, None)
        last = self._seen.get(raw)
        if last is not None and now_s - last < window:
            return True
        self._seen[raw] = now_s
        order.append((now_s, raw))
        return False

    def _destinations(
        self, state: _Channel, frame: Frame, address: Address, only_roles: frozenset[Role] | None
    ) -> tuple[list[str], str | None]:
        divert: Divert | None = None
        for rule in self._diverts:
            if (
                rule.to != state.name
                and rule.to in self._channels
                and rule.match(frame, state.name, state.options.role)
            ):
                divert = rule
                break
        target_system, target_component = frame.target
        out = []
        for name, other in self._channels.items():
            options = other.options
            if name == state.name or not options.routed or address in other.routes or _same_group(other, state):
                continue
            if only_roles is not None and options.role not in only_roles:
                continue
            if divert is not None and options.role in divert.instead_of:
                continue
            if frame.msgid in options.block_out:
                continue
            if target_system != 0:
                if target_component == 0:
                    if not other.has_system(target_system):
                        continue
                elif (target_system, target_component) not in other.routes:
                    continue
            out.append(name)
        return out, (divert.to if divert is not None else None)

    def _report(self, kind: str, channel: str, address: Address, detail: str, now_s: float) -> None:
        key = (kind, channel, address)
        last = self._reported.get(key)
        if last is not None and now_s - last < self.config.report_interval_s:
            return
        self._reported[key] = now_s
        _log.warning("%s on channel %s: %s", kind, channel, detail)
        self.events.append(RouterEvent(kind=kind, channel=channel, address=address, detail=detail, time_s=now_s))


def _same_group(a: _Channel, b: _Channel) -> bool:
    return a.options.group is not None and a.options.group == b.options.group


def _is_autopilot(frame: Frame) -> bool:
    return bool(frame.field("autopilot") != _MAV_AUTOPILOT_INVALID and frame.field("type") != _MAV_TYPE_GCS)
