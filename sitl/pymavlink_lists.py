#!/usr/bin/env python3
"""Read a vehicle's mission, fence and rally lists with pymavlink: a ground
station independent of dhole's codec and protocol code, for checking what
a vehicle (dhole's mock, or SITL) really holds after `dhole upload`
(tests/link_fence.rs runs it when pymavlink is installed:
`pip install pymavlink`).

It connects with `udpout:HOST:PORT`, waits for the vehicle's HEARTBEAT,
downloads each list with MISSION_REQUEST_LIST / MISSION_REQUEST_INT for
mission_type 0 (mission), 1 (fence) and 2 (rally), retrying on silence,
and prints one JSON object per list:
{"mission_type": T, "items": [[seq, command, frame, param1, x, y, z], ...]}

    sitl/pymavlink_lists.py --connect udpout:127.0.0.1:14550
"""
import argparse
import json
import os
import sys
import time

ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
ap.add_argument("--connect", required=True)
ap.add_argument("--timeout", type=float, default=0.5, help="seconds per message before asking again")
ap.add_argument("--retries", type=int, default=20)
args = ap.parse_args()

os.environ["MAVLINK20"] = "1"
from pymavlink import mavutil  # noqa: E402

mav = mavutil.mavlink_connection(args.connect, source_system=254, source_component=190, dialect="ardupilotmega")
deadline = time.time() + 10
while True:
    mav.mav.heartbeat_send(mavutil.mavlink.MAV_TYPE_GCS, mavutil.mavlink.MAV_AUTOPILOT_INVALID, 0, 0, 0)
    hb = mav.recv_match(type="HEARTBEAT", blocking=True, timeout=0.5)
    if hb is not None and hb.get_srcSystem() != 254 and hb.type != mavutil.mavlink.MAV_TYPE_GCS:
        break
    if time.time() > deadline:
        sys.exit("no vehicle HEARTBEAT")
target = (hb.get_srcSystem(), hb.get_srcComponent())


def ask(send, want, check):
    """Send, and send again on silence, until a message of type `want`
    passing `check` arrives."""
    for _ in range(args.retries):
        send()
        end = time.time() + args.timeout
        while time.time() < end:
            m = mav.recv_match(type=want, blocking=True, timeout=max(0.01, end - time.time()))
            if m is not None and check(m):
                return m
    sys.exit(f"no {want} after {args.retries} tries")


for mission_type in (0, 1, 2):
    count = ask(
        lambda: mav.mav.mission_request_list_send(*target, mission_type),
        "MISSION_COUNT",
        lambda m: m.mission_type == mission_type,
    ).count
    items = []
    for seq in range(count):
        it = ask(
            lambda: mav.mav.mission_request_int_send(*target, seq, mission_type),
            "MISSION_ITEM_INT",
            lambda m: m.seq == seq and m.mission_type == mission_type,
        )
        items.append([it.seq, it.command, it.frame, it.param1, it.x, it.y, it.z])
    mav.mav.mission_ack_send(*target, mavutil.mavlink.MAV_MISSION_ACCEPTED, mission_type)
    print(json.dumps({"mission_type": mission_type, "items": items}), flush=True)
