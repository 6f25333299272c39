#!/usr/bin/env python3
"""A minimal vehicle side of the MAVLink mission protocol written with
pymavlink: an implementation independent of dhole's own codec and mock, for
checking that `dhole upload/download/clear` interoperate with another
MAVLink stack (tests/link_pymavlink.rs runs it when pymavlink is installed:
`pip install pymavlink`).

It listens on UDP (udpin), prints `listening on udpin:HOST:PORT`, sends a
1 Hz HEARTBEAT (quadrotor, MAV_AUTOPILOT_GENERIC: no home item) to whoever
spoke last, asks for items with MISSION_REQUEST_INT, and after each accepted
upload or clear writes what it holds to --store as JSON lines
(command frame x y z), for a check that does not trust dhole's download.
It answers PARAM_REQUEST_READ by name from ArduCopter's defaults for the
flight parameters (WPNAV_*, LAND_*, FENCE_*, TERRAIN_ENABLE, ...), with
`--param NAME=VALUE` over them; a name it does not hold gets no answer.

    sitl/pymavlink_vehicle.py --port 0 --store /tmp/held.jsonl [--mavlink1] [--param FENCE_ENABLE=1]
"""
import argparse
import json
import os
import sys
import time

ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
ap.add_argument("--host", default="127.0.0.1")
ap.add_argument("--port", type=int, default=0)
ap.add_argument("--store", default=None)
ap.add_argument("--mavlink1", action="store_true", help="speak MAVLink 1 only")
ap.add_argument("--param", action="append", default=[], metavar="NAME=VALUE")
args = ap.parse_args()

# ArduCopter 4.x defaults, in its own units (cm/s, cm/s/s, m).
params = {
    "WPNAV_SPEED": 1000, "WPNAV_SPEED_UP": 250, "WPNAV_SPEED_DN": 150, "WPNAV_ACCEL": 250,
    "WPNAV_ACCEL_Z": 100, "WPNAV_JERK": 1, "WPNAV_RADIUS": 200, "LAND_SPEED": 50,
    "LAND_SPEED_HIGH": 0, "LAND_ALT_LOW": 1000, "WP_YAW_BEHAVIOR": 2, "FENCE_ENABLE": 0,
    "FENCE_TYPE": 7, "FENCE_ALT_MAX": 100, "FENCE_RADIUS": 300, "FENCE_MARGIN": 2,
    "TERRAIN_ENABLE": 1, "PILOT_TKOFF_ALT": 0, "AUTO_OPTIONS": 0,
}
for spec in args.param:
    name, _, value = spec.partition("=")
    params[name.strip().upper()] = float(value)
names = list(params)

# pymavlink picks the protocol version at import time.
if args.mavlink1:
    os.environ.pop("MAVLINK20", None)
else:
    os.environ["MAVLINK20"] = "1"
from pymavlink import mavutil  # noqa: E402

mav = mavutil.mavlink_connection(
    f"udpin:{args.host}:{args.port}", source_system=1, source_component=1, dialect="ardupilotmega"
)
host, port = mav.port.getsockname()[:2]
print(f"listening on udpin:{host}:{port}", flush=True)
m = mavutil.mavlink

held = []        # MISSION_ITEM_INT messages, seq order
upload = None    # {"count": n, "items": [...], "gcs": (sys, comp)}
last_beat = 0.0
peers = set()


def store():
    if args.store:
        tmp = args.store + ".tmp"
        with open(tmp, "w") as f:
            for it in held:
                f.write(json.dumps([it.command, it.frame, it.x, it.y, it.z]) + "\n")
        os.replace(tmp, args.store)


def request(gcs, seq):
    mav.mav.mission_request_int_send(gcs[0], gcs[1], seq, 0)


while True:
    now = time.time()
    # udpin sends to every peer heard so far (none yet: nothing is sent).
    if now - last_beat >= 1.0:
        mav.mav.heartbeat_send(m.MAV_TYPE_QUADROTOR, m.MAV_AUTOPILOT_GENERIC, 0, 0, m.MAV_STATE_STANDBY)
        last_beat = now
    msg = mav.recv_match(blocking=True, timeout=0.05)
    if msg is None:
        if upload and now - upload["asked"] > 0.5:
            upload["asked"] = now
            request(upload["gcs"], len(upload["items"]))
        continue
    kind = msg.get_type()
    gcs = (msg.get_srcSystem(), msg.get_srcComponent())
    # This vehicle keeps a mission only: fence and rally lists
    # (mission_type 1, 2) are answered as a vehicle without them answers.
    listed = kind in ("MISSION_COUNT", "MISSION_REQUEST_LIST", "MISSION_REQUEST_INT", "MISSION_REQUEST", "MISSION_CLEAR_ALL")
    if listed and getattr(msg, "mission_type", 0) not in (0, 255):
        mav.mav.mission_ack_send(gcs[0], gcs[1], m.MAV_MISSION_UNSUPPORTED, msg.mission_type)
        continue
    if kind == "HEARTBEAT" and gcs not in peers:
        peers.add(gcs)
        last_beat = 0.0  # greet a new peer at once
    elif kind == "MISSION_COUNT":
        if msg.count == 0:
            held, upload = [], None
            store()
            mav.mav.mission_ack_send(gcs[0], gcs[1], m.MAV_MISSION_ACCEPTED, 0)
        else:
            upload = {"count": msg.count, "items": [], "gcs": gcs, "asked": now}
            request(gcs, 0)
    elif kind == "MISSION_ITEM_INT" and upload and gcs == upload["gcs"]:
        if msg.seq == len(upload["items"]):
            upload["items"].append(msg)
            if len(upload["items"]) == upload["count"]:
                held, upload = upload["items"], None
                store()
                mav.mav.mission_ack_send(gcs[0], gcs[1], m.MAV_MISSION_ACCEPTED, 0)
            else:
                upload["asked"] = now
                request(gcs, msg.seq + 1)
    elif kind == "MISSION_REQUEST_LIST":
        mav.mav.mission_count_send(gcs[0], gcs[1], len(held), 0)
    elif kind in ("MISSION_REQUEST_INT", "MISSION_REQUEST"):
        if msg.seq < len(held):
            it = held[msg.seq]
            mav.mav.mission_item_int_send(
                gcs[0], gcs[1], msg.seq, it.frame, it.command, 0, it.autocontinue,
                it.param1, it.param2, it.param3, it.param4, it.x, it.y, it.z, 0)
    elif kind == "PARAM_REQUEST_READ":
        name = msg.param_id if isinstance(msg.param_id, str) else msg.param_id.decode(errors="replace")
        name = name.rstrip("\x00")
        if msg.param_index >= 0 and msg.param_index < len(names):
            name = names[msg.param_index]
        if name in params:
            mav.mav.param_value_send(
                name.encode(), float(params[name]), m.MAV_PARAM_TYPE_REAL32, len(names), names.index(name))
    elif kind == "MISSION_CLEAR_ALL":
        held, upload = [], None
        store()
        mav.mav.mission_ack_send(gcs[0], gcs[1], m.MAV_MISSION_ACCEPTED, 0)
    sys.stdout.flush()
