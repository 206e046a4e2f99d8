"""Download and clear scripted message by message with an explicit clock."""

from __future__ import annotations

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from tests.vehicle_link.scripted import PEER, ack, count, item_msg, kinds, make_item, unrelated
from vehicle_link.errors import MissionCancelled, MissionRejected, MissionTimeout
from vehicle_link.mission_clear import MissionClear
from vehicle_link.mission_download import MissionDownload
from vehicle_link.transfer import TransferTimings

TIMINGS = TransferTimings(retry_s=0.5, inactivity_timeout_s=5.0)


def _download(mission_type: int = 0) -> MissionDownload:
    return MissionDownload(peer=PEER, mission_type=mission_type, timings=TIMINGS)


def test_download_requests_list_and_resends_it() -> None:
    download = _download()
    assert kinds(download.start(0.0)) == ["MISSION_REQUEST_LIST"]
    assert download.on_tick(0.4) == []
    assert kinds(download.on_tick(0.5)) == ["MISSION_REQUEST_LIST"]
    out = download.on_message(count(2), 0.7)
    assert kinds(out) == ["MISSION_REQUEST_INT"] and out[0].seq == 0


def test_download_receives_items_in_order_and_acks() -> None:
    download = _download()
    download.start(0.0)
    download.on_message(count(3), 0.1)
    assert download.on_message(item_msg(0), 0.2)[0].seq == 1
    assert download.on_message(item_msg(1), 0.3)[0].seq == 2
    out = download.on_message(item_msg(2), 0.4)
    assert kinds(out) == ["MISSION_ACK"] and out[0].type == 0
    assert download.outcome is not None and download.outcome.ok
    received = download.outcome.items
    assert [i.seq for i in received] == [0, 1, 2]
    assert all(r.same_content(make_item(r.seq)) for r in received)


def test_download_deduplicates_items_and_counts() -> None:
    download = _download()
    download.start(0.0)
    download.on_message(count(3), 0.1)
    assert download.on_message(count(3), 0.11) == []
    download.on_message(item_msg(0), 0.2)
    assert download.on_message(item_msg(0), 0.21) == []
    download.on_message(item_msg(1), 0.3)
    assert download.on_message(item_msg(0), 0.31) == []
    download.on_message(item_msg(2), 0.4)
    assert download.outcome is not None and [i.seq for i in download.outcome.items] == [0, 1, 2]
    assert download.stats.duplicates_received == 3


def test_download_rerequests_a_missing_item() -> None:
    download = _download()
    download.start(0.0)
    download.on_message(count(3), 0.1)
    assert download.on_message(item_msg(2), 0.2) == []  # out of order: not stored, not answered
    out = download.on_tick(0.6)
    assert kinds(out) == ["MISSION_REQUEST_INT"] and out[0].seq == 0
    download.on_message(item_msg(0), 0.7)
    out = download.on_tick(1.2)
    assert out[0].seq == 1 and download.stats.resends == 2


def test_download_empty_mission() -> None:
    download = _download()
    download.start(0.0)
    out = download.on_message(count(0), 0.1)
    assert kinds(out) == ["MISSION_ACK"] and out[0].type == 0
    assert download.outcome is not None and download.outcome.ok and download.outcome.items == ()


def test_download_gives_up_after_inactivity_deadline() -> None:
    download = _download()
    download.start(0.0)
    download.on_message(count(2), 1.0)
    for k in range(1, 11):
        download.on_tick(1.0 + 0.5 * k - 0.01)
    assert download.outcome is None
    download.on_tick(6.0)
    assert download.outcome is not None and isinstance(download.outcome.error, MissionTimeout)
    assert download.outcome.items == ()


@pytest.mark.parametrize("result", [1, 3, 4, 5, 13, 14])
def test_download_nack(result: int) -> None:
    download = _download()
    download.start(0.0)
    download.on_message(ack(result), 0.1)
    assert download.outcome is not None
    assert isinstance(download.outcome.error, MissionRejected) and download.outcome.error.result == result


def test_download_ignores_an_accepted_ack() -> None:
    download = _download()
    download.start(0.0)
    download.on_message(ack(0), 0.1)
    assert download.outcome is None


def test_download_cancel() -> None:
    download = _download()
    download.start(0.0)
    download.on_message(count(5), 0.1)
    out = download.cancel(0.2)
    assert kinds(out) == ["MISSION_ACK"] and out[0].type == 15
    assert download.outcome is not None and isinstance(download.outcome.error, MissionCancelled)


def test_download_ignores_unrelated_messages() -> None:
    download = _download()
    download.start(0.0)
    for msg in unrelated():
        assert download.on_message(msg, 0.05) == []
    download.on_message(count(1), 0.1)
    for msg in unrelated():
        download.on_message(msg, 0.15)
    download.on_message(item_msg(0), 0.2)
    assert download.outcome is not None and len(download.outcome.items) == 1


def test_download_of_rally_points() -> None:
    download = _download(mission_type=2)
    assert download.start(0.0)[0].mission_type == 2
    assert download.on_message(count(1), 0.1) == []
    assert download.on_message(count(1, mission_type=2), 0.1)[0].mission_type == 2
    download.on_message(item_msg(0, mission_type=2), 0.2)
    assert download.outcome is not None and download.outcome.items[0].mission_type == 2


def test_clear_resends_until_ack() -> None:
    clear = MissionClear(peer=PEER, timings=TIMINGS)
    assert kinds(clear.start(0.0)) == ["MISSION_CLEAR_ALL"]
    assert clear.on_tick(0.2) == []
    assert kinds(clear.on_tick(0.5)) == ["MISSION_CLEAR_ALL"]
    clear.on_message(ack(0, mission_type=1), 0.6)
    assert clear.outcome is None
    clear.on_message(ack(0), 0.7)
    assert clear.outcome is not None and clear.outcome.ok and clear.stats.resends == 1


def test_clear_rejected_and_timeout() -> None:
    clear = MissionClear(peer=PEER, timings=TIMINGS)
    clear.start(0.0)
    clear.on_message(ack(14), 0.1)
    assert clear.outcome is not None and isinstance(clear.outcome.error, MissionRejected)
    clear = MissionClear(peer=PEER, timings=TIMINGS)
    clear.start(0.0)
    clear.on_tick(5.0)
    assert clear.outcome is not None and isinstance(clear.outcome.error, MissionTimeout)


def test_download_pipelines_requests_within_the_window() -> None:
    download = MissionDownload(peer=PEER, timings=TIMINGS, window=3)
    download.start(0.0)
    assert [m.seq for m in download.on_message(count(5), 0.1)] == [0, 1, 2]
    assert download.on_message(item_msg(1), 0.2) == []  # kept, but 0 is still missing
    assert download.on_message(item_msg(4), 0.2) == [] and download.stats.ignored == 1  # outside the window
    assert [m.seq for m in download.on_message(item_msg(0), 0.3)] == [3, 4]
    assert download.on_message(item_msg(1), 0.3) == [] and download.stats.duplicates_received == 1
    download.on_message(item_msg(4), 0.4)
    download.on_message(item_msg(3), 0.4)
    out = download.on_message(item_msg(2), 0.5)
    assert kinds(out) == ["MISSION_ACK"]
    assert download.outcome is not None and [i.seq for i in download.outcome.items] == [0, 1, 2, 3, 4]


def test_download_rerequests_only_the_missing_items_of_the_window() -> None:
    download = MissionDownload(peer=PEER, timings=TIMINGS, window=4)
    download.start(0.0)
    download.on_message(count(4), 0.0)
    download.on_message(item_msg(1), 0.1)
    download.on_message(item_msg(3), 0.1)
    assert download.on_tick(0.2) == []
    assert [m.seq for m in download.on_tick(0.25)] == [0, 2]
    assert download.stats.resends == 2
    with pytest.raises(ValueError, match="window"):
        MissionDownload(peer=PEER, window=0)


_EVENTS = st.lists(
    st.one_of(
        st.tuples(st.just("count"), st.integers(0, 5)),
        st.tuples(st.just("item"), st.integers(0, 7)),
        st.tuples(st.just("ack"), st.sampled_from([0, 0, 1, 15])),
        st.tuples(st.just("unrelated"), st.integers(0, len(unrelated()) - 1)),
        st.tuples(st.just("tick"), st.floats(0.0, 1.0)),
    ),
    max_size=50,
)


@settings(max_examples=300, deadline=None, derandomize=True)
@given(events=_EVENTS, window=st.integers(1, 4))
def test_download_invariants_under_any_message_sequence(events: list[tuple[str, float]], window: int) -> None:
    """Requests stay inside the announced count, a success holds every item once and in order, nothing goes
    out after the end, and silence for the deadline always ends the transfer."""
    download = MissionDownload(peer=PEER, timings=TIMINGS, window=window)
    download.start(0.0)
    now, announced, noise = 0.0, None, unrelated()
    for kind, value in events:
        ended_before = download.outcome is not None
        if kind == "count":
            out = download.on_message(count(int(value)), now)
            announced = int(value) if announced is None and not ended_before else announced
        elif kind == "item":
            out = download.on_message(item_msg(int(value)), now)
        elif kind == "ack":
            out = download.on_message(ack(int(value)), now)
        elif kind == "unrelated":
            out = download.on_message(noise[int(value)], now)
        else:
            now += value
            out = download.on_tick(now)
        assert not (ended_before and out)
        for msg in out:
            if msg.get_type() == "MISSION_REQUEST_INT":
                assert announced is not None and 0 <= msg.seq < announced
    if download.outcome is not None and download.outcome.ok:
        assert announced is not None and [i.seq for i in download.outcome.items] == list(range(announced))
    download.on_tick(now + 5.01)
    assert download.outcome is not None
