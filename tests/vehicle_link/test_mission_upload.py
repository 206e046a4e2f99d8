"""Upload scripted message by message with an explicit clock (after MAVSDK's transfer tests)."""

from __future__ import annotations

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from tests.vehicle_link.scripted import PEER, ack, items, kinds, request, unrelated
from vehicle_link.errors import MissionCancelled, MissionProtocolError, MissionRejected, MissionTimeout
from vehicle_link.mission_upload import MissionUpload
from vehicle_link.transfer import TransferTimings

TIMINGS = TransferTimings(retry_s=0.5, inactivity_timeout_s=5.0)


def _upload(n: int = 3, mission_type: int = 0) -> MissionUpload:
    return MissionUpload(items(n, mission_type), peer=PEER, mission_type=mission_type, timings=TIMINGS)


def _run_to_last_item(upload: MissionUpload, n: int) -> None:
    upload.start(0.0)
    for seq in range(n):
        upload.on_message(request(seq), 0.1 * (seq + 1))


def test_upload_sends_count_first() -> None:
    out = _upload(3).start(0.0)
    assert kinds(out) == ["MISSION_COUNT"]
    assert (out[0].count, out[0].target_system, out[0].target_component, out[0].mission_type) == (3, 1, 1, 0)


def test_upload_resends_count_until_first_request() -> None:
    upload = _upload(3)
    upload.start(0.0)
    assert upload.on_tick(0.4) == []
    assert kinds(upload.on_tick(0.5)) == ["MISSION_COUNT"]
    assert kinds(upload.on_tick(1.0)) == ["MISSION_COUNT"]
    assert kinds(upload.on_message(request(0), 1.2)) == ["MISSION_ITEM_INT"]
    assert upload.on_tick(1.7) == [] and upload.on_tick(2.5) == []  # the vehicle drives once it has requested
    assert upload.stats.resends == 2


def test_upload_answers_each_request_and_succeeds_on_ack() -> None:
    upload = _upload(3)
    upload.start(0.0)
    for seq in range(3):
        out = upload.on_message(request(seq), 0.1 * (seq + 1))
        assert kinds(out) == ["MISSION_ITEM_INT"] and out[0].seq == seq
        assert out[0].x == 473977420 + seq and out[0].frame == 3
    assert upload.outcome is None
    upload.on_message(ack(0), 0.5)
    assert upload.outcome is not None and upload.outcome.ok
    assert upload.stats.done == 3


def test_upload_resends_mission_items() -> None:
    upload = _upload(3)
    upload.start(0.0)
    upload.on_message(request(0), 0.1)
    out = upload.on_message(request(0), 0.4)
    assert kinds(out) == ["MISSION_ITEM_INT"] and out[0].seq == 0
    assert upload.stats.duplicates_received == 1


def test_upload_answers_older_seq_requests() -> None:
    upload = _upload(4)
    upload.start(0.0)
    for seq in (0, 1, 2):
        upload.on_message(request(seq), 0.1)
    out = upload.on_message(request(1), 0.2)
    assert [m.seq for m in out] == [1]


def test_upload_answers_legacy_mission_request_with_item_int() -> None:
    upload = _upload(2)
    upload.start(0.0)
    out = upload.on_message(request(0, legacy=True), 0.1)
    assert kinds(out) == ["MISSION_ITEM_INT"]


def test_upload_ignores_requests_beyond_count() -> None:
    upload = _upload(2)
    upload.start(0.0)
    assert upload.on_message(request(2), 0.1) == []
    assert upload.on_message(request(500), 0.2) == []
    assert upload.stats.ignored == 2
    # ignored requests do not count as activity: the deadline still runs from the start
    upload.on_tick(5.0)
    assert upload.outcome is not None and isinstance(upload.outcome.error, MissionTimeout)


def test_upload_resends_last_item_until_ack() -> None:
    upload = _upload(3)
    _run_to_last_item(upload, 3)
    resent = [upload.on_tick(0.31 + 0.5 * k) for k in range(1, 6)]
    assert all(kinds(out) == ["MISSION_ITEM_INT"] and out[0].seq == 2 for out in resent)
    upload.on_message(ack(0), 3.0)
    assert upload.outcome is not None and upload.outcome.ok
    assert upload.on_tick(4.0) == []


def test_upload_gives_up_after_inactivity_deadline() -> None:
    upload = _upload(3)
    upload.start(0.0)
    upload.on_message(request(0), 1.0)
    upload.on_tick(5.9)
    assert upload.outcome is None
    upload.on_tick(6.0)
    assert upload.outcome is not None
    error = upload.outcome.error
    assert isinstance(error, MissionTimeout) and error.stage == "sending items" and error.inactivity_s == 5.0


def test_upload_inactivity_is_a_deadline_not_a_retry_count() -> None:
    """A slow link that answers every 4 s keeps the transfer alive through many re-sends of the last item."""
    upload = _upload(2)
    upload.start(0.0)
    upload.on_message(request(0), 0.1)
    now = 0.1
    for _ in range(10):  # the vehicle keeps re-requesting the last item, 4 s apart
        for step in range(8):
            upload.on_tick(now + 0.5 * step)
        now += 4.0
        upload.on_message(request(1), now)
    assert upload.outcome is None and upload.stats.resends > 5
    upload.on_message(ack(0), now + 0.1)
    assert upload.outcome is not None and upload.outcome.ok


def test_upload_ack_arrives_too_early() -> None:
    upload = _upload(3)
    upload.start(0.0)
    upload.on_message(request(0), 0.1)
    upload.on_message(ack(0), 0.2)
    upload.on_tick(2.6)
    assert upload.outcome is None  # the vehicle may still request (a stale ACK)...
    upload.on_tick(2.7)  # ...but it did not: the vehicle ACKed too early
    assert upload.outcome is not None and isinstance(upload.outcome.error, MissionProtocolError)
    assert "sent 1 of 3" in str(upload.outcome.error)


def test_upload_a_stale_ack_after_the_first_request_is_not_an_error_when_requests_go_on() -> None:
    upload = _upload(3)
    upload.start(0.0)
    upload.on_message(request(0), 0.1)
    upload.on_message(ack(0), 0.12)  # delayed by a reordering link: the ACK of the CLEAR_ALL before
    assert upload.outcome is None
    upload.on_message(request(1), 0.3)
    upload.on_message(request(2), 0.4)
    upload.on_tick(3.0)
    assert upload.outcome is None
    upload.on_message(ack(0), 3.1)
    assert upload.outcome is not None and upload.outcome.ok


def test_upload_stale_ack_before_first_request_is_not_success() -> None:
    upload = _upload(3)
    upload.start(0.0)
    upload.on_message(ack(0), 0.05)
    assert upload.outcome is None
    upload.on_message(request(0), 0.1)
    assert upload.outcome is None


@pytest.mark.parametrize("result", range(1, 15))
def test_upload_nack_maps_every_result(result: int) -> None:
    upload = _upload(3)
    upload.start(0.0)
    upload.on_message(request(0), 0.1)
    upload.on_message(ack(result), 0.2)
    assert upload.outcome is not None
    error = upload.outcome.error
    assert isinstance(error, MissionRejected) and error.result == result and error.mission_type == 0
    assert str(result) in str(error) and error.result_name.isupper()


def test_upload_nack_on_count() -> None:
    upload = _upload(3)
    upload.start(0.0)
    upload.on_message(ack(4), 0.1)  # NO_SPACE
    assert upload.outcome is not None and isinstance(upload.outcome.error, MissionRejected)
    assert upload.outcome.error.result_name == "NO_SPACE"


def test_upload_cancelled_by_vehicle() -> None:
    upload = _upload(3)
    upload.start(0.0)
    upload.on_message(ack(15), 0.1)
    assert upload.outcome is not None
    assert isinstance(upload.outcome.error, MissionCancelled) and upload.outcome.error.by_vehicle


def test_upload_cancel_sends_operation_cancelled() -> None:
    upload = _upload(3)
    upload.start(0.0)
    upload.on_message(request(0), 0.1)
    out = upload.cancel(0.2)
    assert kinds(out) == ["MISSION_ACK"] and out[0].type == 15 and out[0].target_system == 1
    assert upload.outcome is not None and isinstance(upload.outcome.error, MissionCancelled)
    assert not upload.outcome.error.by_vehicle
    assert upload.on_message(request(1), 0.3) == [] and upload.on_tick(1.0) == []
    assert upload.cancel(0.4) == []


def test_upload_ignores_unrelated_messages() -> None:
    upload = _upload(2)
    upload.start(0.0)
    for index, msg in enumerate(unrelated()):
        assert upload.on_message(msg, 0.01 * index) == []
    assert upload.outcome is None
    upload.on_message(request(0), 0.2)
    upload.on_message(request(1), 0.3)
    for msg in unrelated():
        upload.on_message(msg, 0.35)
    assert upload.outcome is None
    upload.on_message(ack(0), 0.4)
    assert upload.outcome is not None and upload.outcome.ok


def test_upload_of_fence_items_uses_the_fence_mission_type() -> None:
    upload = _upload(1, mission_type=1)
    assert upload.start(0.0)[0].mission_type == 1
    assert upload.on_message(request(0), 0.1) == []  # a mission-type request is not ours
    assert upload.on_message(request(0, mission_type=1), 0.2)[0].mission_type == 1
    upload.on_message(ack(0, mission_type=1), 0.3)
    assert upload.outcome is not None and upload.outcome.ok


def test_upload_empty_mission() -> None:
    upload = _upload(0)
    assert upload.start(0.0)[0].count == 0
    upload.on_message(ack(0), 0.1)
    assert upload.outcome is not None and upload.outcome.ok


def test_upload_rejects_items_out_of_sequence() -> None:
    with pytest.raises(ValueError, match=r"items\[1\]\.seq"):
        MissionUpload([items(1)[0], items(1)[0]], peer=PEER)


def test_upload_cannot_start_twice() -> None:
    upload = _upload(1)
    upload.start(0.0)
    with pytest.raises(RuntimeError):
        upload.start(0.1)


_EVENTS = st.lists(
    st.one_of(
        st.tuples(st.just("request"), st.integers(0, 6)),
        st.tuples(st.just("unrelated"), st.integers(0, len(unrelated()) - 1)),
        st.tuples(st.just("ack"), st.sampled_from([0, 0, 0, 4, 15])),
        st.tuples(st.just("tick"), st.floats(0.0, 2.0)),
    ),
    max_size=40,
)


@settings(max_examples=300, deadline=None, derandomize=True)
@given(events=_EVENTS)
def test_upload_invariants_under_any_message_sequence(events: list[tuple[str, float]]) -> None:
    """Whatever arrives: replies carry the requested seq, success needs the last item sent and an ACCEPTED ACK,
    nothing is sent after the end, and silence for the deadline always ends the transfer."""
    n = 4
    upload = _upload(n)
    upload.start(0.0)
    now, last_requested, noise = 0.0, False, unrelated()
    for kind, value in events:
        ended_before = upload.outcome is not None
        if kind == "request":
            out = upload.on_message(request(int(value)), now)
            assert [m.seq for m in out] == ([int(value)] if int(value) < n and not ended_before else [])
            last_requested |= int(value) == n - 1 and not ended_before
        elif kind == "unrelated":
            assert upload.on_message(noise[int(value)], now) == []
        elif kind == "ack":
            assert upload.on_message(ack(int(value)), now) == []
            if upload.outcome is not None and upload.outcome.ok and not ended_before:
                assert last_requested and value == 0
        else:
            now += value
            out = upload.on_tick(now)
            assert not (ended_before and out)
    upload.on_tick(now + 5.01)  # (not exactly 5.0: float sums)
    assert upload.outcome is not None


def test_upload_keeps_resending_count_after_a_stale_request() -> None:
    upload = _upload(3)
    upload.start(0.0)
    assert [m.seq for m in upload.on_message(request(2), 0.1)] == [2]  # late, from an earlier upload
    assert kinds(upload.on_tick(0.6)) == ["MISSION_COUNT"]
    upload.on_message(request(0), 0.7)
    assert upload.on_tick(1.2) == [] and upload.stage == "sending items"
