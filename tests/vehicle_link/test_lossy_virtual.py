"""Upload and download through a virtual lossy network at production timings, in virtual time (deterministic)."""

from __future__ import annotations

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from tests.vehicle_link.scripted import PEER, items
from tests.vehicle_link.vehicle_model import VehicleModel
from tests.vehicle_link.virtual_net import VirtualNet
from vehicle_link.errors import MissionTimeout
from vehicle_link.mission_download import MissionDownload
from vehicle_link.mission_item import item_from_message
from vehicle_link.mission_upload import MissionUpload
from vehicle_link.transfer import TransferTimings

PRODUCTION = TransferTimings()


def _stored_matches(vehicle: VehicleModel, n: int) -> bool:
    mission = items(n)
    stored = [item_from_message(m) for m in vehicle.stored]
    return len(stored) == n and all(a.same_content(b) for a, b in zip(mission, stored, strict=True))


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_upload_500_items_at_30_percent_loss_each_way(seed: int) -> None:
    vehicle = VehicleModel(rerequest_s=0.25)
    upload = MissionUpload(items(500), peer=PEER, timings=PRODUCTION)
    net = VirtualNet(loss=0.3, duplicate=0.05, reorder=0.1, seed=seed)
    net.run(upload, vehicle)
    assert upload.outcome is not None and upload.outcome.ok, upload.outcome
    assert _stored_matches(vehicle, 500)
    assert vehicle.items_received == 500 and vehicle.uploads_completed == 1  # every item once, in order
    assert net.dropped > 0.2 * (net.dropped + net.delivered)  # the loss really happened


@pytest.mark.parametrize("window", [1, 4])
def test_download_500_items_at_30_percent_loss_each_way(window: int) -> None:
    vehicle = VehicleModel()
    VirtualNet().run(MissionUpload(items(500), peer=PEER), vehicle)
    assert _stored_matches(vehicle, 500)
    download = MissionDownload(peer=PEER, timings=PRODUCTION, window=window)
    VirtualNet(loss=0.3, duplicate=0.05, reorder=0.1, seed=window).run(download, vehicle)
    assert download.outcome is not None and download.outcome.ok
    mission = items(500)
    assert all(a.same_content(b) for a, b in zip(mission, download.outcome.items, strict=True))
    assert len(download.outcome.items) == 500


def test_upload_gives_up_exactly_at_the_deadline_when_the_link_dies() -> None:
    vehicle = VehicleModel()
    upload = MissionUpload(items(10), peer=PEER, timings=PRODUCTION)
    end_s = VirtualNet(loss=1.0).run(upload, vehicle)
    assert upload.outcome is not None and isinstance(upload.outcome.error, MissionTimeout)
    assert end_s == pytest.approx(5.0, abs=0.011) and upload.stats.resends == 9
    assert vehicle.stored == []


@settings(max_examples=30, deadline=None, derandomize=True)
@given(seed=st.integers(0, 2**31), loss=st.floats(0.0, 0.3), duplicate=st.floats(0.0, 0.3), n=st.integers(0, 40))
def test_upload_then_download_survive_any_loss_pattern_up_to_30_percent(
    seed: int, loss: float, duplicate: float, n: int
) -> None:
    vehicle = VehicleModel()
    upload = MissionUpload(items(n), peer=PEER)
    VirtualNet(loss=loss, duplicate=duplicate, reorder=0.2, seed=seed).run(upload, vehicle)
    assert upload.outcome is not None and upload.outcome.ok
    assert _stored_matches(vehicle, n) and vehicle.items_received == n
    download = MissionDownload(peer=PEER, window=3)
    VirtualNet(loss=loss, duplicate=duplicate, reorder=0.2, seed=seed + 1).run(download, vehicle)
    assert download.outcome is not None and download.outcome.ok
    assert [i.seq for i in download.outcome.items] == list(range(n))
