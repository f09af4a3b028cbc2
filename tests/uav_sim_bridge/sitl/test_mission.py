"""Mission protocol state machine, vehicle side, without sockets."""

from __future__ import annotations

from pymavlink.dialects.v20 import common as mavlink
from uav_sim_bridge.sitl.mission import MissionStore, MissionTransfer


class _Clock:
    def __init__(self) -> None:
        self.now_s = 0.0

    def __call__(self) -> float:
        return self.now_s


def _from_gcs(msg):
    msg._header = mavlink.MAVLink_header(msg.id, srcSystem=255, srcComponent=190)  # as if received
    return msg


def _item(seq, command=mavlink.MAV_CMD_NAV_WAYPOINT):
    return _from_gcs(mavlink.MAVLink_mission_item_int_message(
        1, 1, seq, mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, command, 0, 1, 0, 0.5, 0, 0,
        473977420 + seq, 85455940, 3.0, 0))


def test_upload_download_round_trip():
    store = MissionStore()
    transfer = MissionTransfer(store)
    out: list = []
    transfer.handle(_from_gcs(mavlink.MAVLink_mission_count_message(1, 1, 3, 0)), out.append)
    for seq in range(3):
        assert out[-1].get_type() == "MISSION_REQUEST_INT" and out[-1].seq == seq
        transfer.handle(_item(seq), out.append)
    assert out[-1].get_type() == "MISSION_ACK" and out[-1].type == mavlink.MAV_MISSION_ACCEPTED
    assert [i.x for i in store.get()] == [473977420, 473977421, 473977422]
    transfer.handle(_from_gcs(mavlink.MAVLink_mission_request_list_message(1, 1, 0)), out.append)
    assert out[-1].get_type() == "MISSION_COUNT" and out[-1].count == 3
    transfer.handle(_from_gcs(mavlink.MAVLink_mission_request_int_message(1, 1, 1, 0)), out.append)
    assert out[-1].get_type() == "MISSION_ITEM_INT" and out[-1].x == 473977421


def test_timeouts_retry_then_cancel():
    clock = _Clock()
    transfer = MissionTransfer(MissionStore(), retry_timeout_s=0.25, max_retries=2, clock=clock)
    out: list = []
    transfer.handle(_from_gcs(mavlink.MAVLink_mission_count_message(1, 1, 2, 0)), out.append)
    for _ in range(3):
        clock.now_s += 0.3
        transfer.poll(out.append)
    kinds = [m.get_type() for m in out]
    assert kinds == ["MISSION_REQUEST_INT"] * 3 + ["MISSION_ACK"]
    assert out[-1].type == mavlink.MAV_MISSION_OPERATION_CANCELLED
    assert not transfer.uploading


def test_out_of_sequence_and_unsupported_items_are_refused():
    store = MissionStore()
    transfer = MissionTransfer(store)
    out: list = []
    transfer.handle(_from_gcs(mavlink.MAVLink_mission_count_message(1, 1, 2, 0)), out.append)
    transfer.handle(_item(1), out.append)
    assert out[-1].type == mavlink.MAV_MISSION_INVALID_SEQUENCE
    transfer.handle(_from_gcs(mavlink.MAVLink_mission_count_message(1, 1, 1, 0)), out.append)
    transfer.handle(_item(0, command=mavlink.MAV_CMD_DO_SET_SERVO), out.append)
    assert out[-1].type == mavlink.MAV_MISSION_UNSUPPORTED
    assert store.get() == []
