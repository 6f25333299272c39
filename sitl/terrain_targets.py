#!/usr/bin/env python3
"""Judge a terrain-frame flight from its .tlog: did the vehicle fly the
waypoints at the DEM's ground plus their height above terrain?

For every waypoint of the plan in MAV_FRAME_GLOBAL_TERRAIN_ALT (10), the
target the vehicle reported while flying to it (POSITION_TARGET_GLOBAL_INT:
the waypoint converted to AMSL through the vehicle's terrain database) is
compared with the DEM's ground there, read by `dhole dem FILE --at` (plus
the plan's recorded shift), plus the waypoint's height above terrain. The
vehicle's own altitude AMSL when it reported the waypoint reached
(MISSION_ITEM_REACHED, last GLOBAL_POSITION_INT before it) is compared
with that target. TERRAIN_REPORT says whether terrain was ever pending.

Prints one line per waypoint and a summary; exit 0 when every waypoint
has a target within --tolerance-m of DEM + height and nothing was pending
after take-off, 1 otherwise, 2 for bad input.

    sitl/terrain_targets.py --plan out/plan.json --tlog out/flight.tlog
"""
import argparse
import json
import os
import statistics
import subprocess
import sys

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--plan", required=True)
    ap.add_argument("--tlog", required=True)
    ap.add_argument("--dhole", default=os.environ.get("DHOLE", os.path.join(ROOT, "target", "debug", "dhole")))
    ap.add_argument("--tolerance-m", type=float, default=5.0)
    args = ap.parse_args()
    try:
        from pymavlink import mavutil
    except ImportError:
        print("pymavlink is not installed (pip install pymavlink)", file=sys.stderr)
        return 2
    try:
        with open(args.plan) as f:
            plan = json.load(f)
        dem = plan["terrain"]["dem"]
        dem_file, shift = dem["file"], float(dem.get("shift_m", 0.0))
        waypoints = [w for w in plan["waypoints"] if w.get("frame") == 10 and w.get("command") == 16]
    except (OSError, ValueError, KeyError, TypeError) as e:
        print(f"{args.plan}: not a plan.json over a DEM with terrain-frame waypoints: {e}", file=sys.stderr)
        return 2
    if not waypoints:
        print(f"{args.plan}: no terrain-frame waypoints (plan with [vehicle] alt_ref = \"terrain\")", file=sys.stderr)
        return 2

    cmd = [args.dhole, "dem", dem_file]
    for w in waypoints:
        cmd += ["--at", f"{w['lat']:.9f},{w['lon']:.9f}"]
    out = subprocess.run(cmd, capture_output=True, text=True)
    if out.returncode != 0:
        print(out.stderr, file=sys.stderr)
        return 2
    ground = [float(l.rsplit(":", 1)[1].split()[0]) + shift for l in out.stdout.splitlines() if l.startswith("at ")]
    if len(ground) != len(waypoints):
        print(f"dhole dem answered {len(ground)} of {len(waypoints)} positions", file=sys.stderr)
        return 2

    log = mavutil.mavlink_connection(args.tlog)
    targets = []          # (lat e7, lon e7, alt AMSL m)
    reached = {}          # seq -> vehicle alt AMSL m
    alt = None
    armed = False
    pending_in_flight = 0
    loaded = 0
    while True:
        msg = log.recv_match(type=["POSITION_TARGET_GLOBAL_INT", "GLOBAL_POSITION_INT", "MISSION_ITEM_REACHED",
                                   "TERRAIN_REPORT", "HEARTBEAT"])
        if msg is None:
            break
        if msg.get_srcSystem() != 1:
            continue
        t = msg.get_type()
        if t == "HEARTBEAT" and msg.get_srcComponent() == 1:
            armed = armed or bool(msg.base_mode & 128)
        elif t == "GLOBAL_POSITION_INT":
            alt = msg.alt / 1000.0
        elif t == "MISSION_ITEM_REACHED" and alt is not None:
            reached.setdefault(msg.seq, alt)
        elif t == "POSITION_TARGET_GLOBAL_INT":
            if not targets or targets[-1] != (msg.lat_int, msg.lon_int, msg.alt):
                targets.append((msg.lat_int, msg.lon_int, msg.alt))
        elif t == "TERRAIN_REPORT" and armed:
            pending_in_flight = max(pending_in_flight, msg.pending)
            loaded = max(loaded, msg.loaded)

    diffs, flown, missing = [], [], []
    for w, g in zip(waypoints, ground):
        lat, lon = round(w["lat"] * 1e7), round(w["lon"] * 1e7)
        hit = next((a for (tl, tn, a) in targets if abs(tl - lat) <= 20 and abs(tn - lon) <= 20), None)
        want = g + w["alt_terrain"]
        if hit is None:
            missing.append(w["index"])
            continue
        diffs.append(hit - want)
        at = reached.get(w["index"])
        if at is not None:
            flown.append(at - hit)
        print(f"waypoint {w['index']:3}: {w['alt_terrain']:6.1f} m above terrain, DEM {g:7.1f} m; "
              f"target {hit:7.1f} m AMSL ({hit - want:+5.1f} m); vehicle at "
              f"{'-' if at is None else f'{at:.1f} m'}")
    worst = max((abs(d) for d in diffs), default=float("nan"))
    print(f"{len(diffs)} of {len(waypoints)} terrain-frame waypoints had a target: target - (DEM + height) "
          f"median {statistics.median(diffs) if diffs else float('nan'):+.2f} m, worst {worst:.2f} m; "
          f"vehicle - target on reaching them median "
          f"{statistics.median(flown) if flown else float('nan'):+.2f} m, worst "
          f"{max((abs(f) for f in flown), default=float('nan')):.2f} m; "
          f"TERRAIN_REPORT in flight: most pending {pending_in_flight}, most loaded {loaded}")
    if missing:
        print(f"no target reported for waypoint(s) {missing}")
    ok = not missing and worst <= args.tolerance_m and pending_in_flight == 0
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
