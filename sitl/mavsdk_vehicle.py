#!/usr/bin/env python3
"""A vehicle played by MAVSDK: its MissionRawServer plugin takes missions
from a ground station and its ParamServer plugin answers parameter reads,
with MAVSDK's own MAVLink stack (codec, framing, mission and parameter
protocols), independent of dhole's. tests/link_mavsdk.rs runs it
(`pip install mavsdk`: the wheel ships the C library it loads).

It listens on UDP (udpin) at --host:--port (a free port when 0), prints
`listening on udpin:HOST:PORT`, and for every mission it accepts writes
one JSON line to --store: the items as MAVSDK decoded them
([seq, frame, command, current, autocontinue, param1..4, x, y, z,
mission_type] each, a NaN as null), and prints `received N items`. The parameters it
answers are ArduCopter's defaults for the flight parameters dhole reads,
as REAL32, with `--param NAME=VALUE` over them.

    sitl/mavsdk_vehicle.py --port 0 --store /tmp/received.jsonl
"""
import argparse
import json
import math
import socket
import sys
import threading
import time

ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
ap.add_argument("--host", default="127.0.0.1")
ap.add_argument("--port", type=int, default=0)
ap.add_argument("--store", required=True)
ap.add_argument("--param", action="append", default=[], metavar="NAME=VALUE")
ap.add_argument("--lifetime-s", type=float, default=120.0, help="exit after this many seconds")
args = ap.parse_args()

try:
    import mavsdk
    from mavsdk import ComponentType, Configuration, Mavsdk
    from mavsdk.plugins.mission_raw_server.mission_raw_server import MissionRawServer
    from mavsdk.plugins.param_server.param_server import ParamServer
except ImportError as e:
    print(f"mavsdk is not installed (pip install mavsdk): {e}", file=sys.stderr)
    sys.exit(3)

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

port = args.port
if port == 0:
    # MAVSDK does not say which port it bound: take a free one first.
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind((args.host, 0))
        port = s.getsockname()[1]

sdk = Mavsdk(Configuration.create_with_component_type(ComponentType.AUTOPILOT))
result = sdk.add_any_connection(f"udpin://{args.host}:{port}")
if result != mavsdk.ConnectionResult.SUCCESS:
    print(f"mavsdk: cannot listen on {args.host}:{port}: {result}", file=sys.stderr)
    sys.exit(3)
server = sdk.server_component()
param_server = ParamServer(server)
for name, value in params.items():
    param_server.provide_param_float(name, float(value))
missions = MissionRawServer(server)
lock = threading.Lock()


def number(v):
    """JSON has no NaN: a NaN parameter (\"unset\") is written as null."""
    return None if isinstance(v, float) and math.isnan(v) else v


def on_mission(result, plan, _user):
    items = [
        [number(v) for v in (i.seq, i.frame, i.command, i.current, i.autocontinue, i.param1,
                             i.param2, i.param3, i.param4, i.x, i.y, i.z, i.mission_type)]
        for i in plan.mission_items
    ]
    with lock:
        with open(args.store, "a") as f:
            f.write(json.dumps({"result": result.name, "items": items}, allow_nan=False) + "\n")
    print(f"received {len(items)} items ({result.name})", flush=True)


missions.subscribe_incoming_mission(on_mission)
print(f"listening on udpin:{args.host}:{port} (MAVSDK {mavsdk.__version__}, library {sdk.version()})",
      flush=True)
end = time.monotonic() + args.lifetime_s
while time.monotonic() < end:
    time.sleep(0.2)
