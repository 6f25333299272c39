#!/usr/bin/env python3
"""Judge a terrain-frame flight from its .tlog: did the vehicle aim where
dhole's model of its terrain says it would?

For every waypoint of the plan in MAV_FRAME_GLOBAL_TERRAIN_ALT (10), the
target the vehicle reported while flying to it (POSITION_TARGET_GLOBAL_INT:
the waypoint converted to AMSL through the vehicle's terrain database) is
compared with the target dhole's flown model gives for it, written by
`dhole export PLAN --format terrain-targets`: the waypoint's height above
terrain on the vehicle's own grid (whole-metre heights every
TERRAIN_SPACING metres, bilinear between them) shifted by AP_Terrain's
reference offset for a vehicle armed at home. The grid spacing is the one
the vehicle reported (TERRAIN_REPORT.spacing); --spacing overrides it.

The DEM's ground there plus the waypoint's height is printed beside each
target for reference: the vehicle's grid misses the DEM's detail between
its posts by metres, which the model accounts for and this script does not
hold against the flight. The vehicle's own altitude AMSL when it reported
the waypoint reached (MISSION_ITEM_REACHED, last GLOBAL_POSITION_INT
before it) is compared with the target. TERRAIN_REPORT says whether the
vehicle ever lacked terrain where it was after arming (spacing 0: no
height there); blocks pending ahead of it (the firmware fetches the
blocks 0.7 of a block around it as it flies) are reported, not failed.

Prints one line per waypoint and a summary; exit 0 when every waypoint
has a target within --tolerance-m of the model's and the vehicle never
lacked terrain under it after arming, 1 otherwise, 2 for bad input.

    sitl/terrain_targets.py --plan out/plan.json --tlog out/flight.tlog
"""
import argparse
import collections
import csv
import json
import os
import statistics
import subprocess
import sys
import tempfile

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def model_targets(dhole, plan, spacing):
    """dhole's targets by item: {item: (target AMSL, ground AMSL)}, and the
    comment line that says how they were computed; None on failure."""
    with tempfile.TemporaryDirectory() as d:
        out = os.path.join(d, "targets.csv")
        cmd = [dhole, "export", plan, "--format", "terrain-targets", "--grid-spacing", str(spacing), "-o", out]
        run = subprocess.run(cmd, capture_output=True, text=True)
        if run.returncode != 0:
            print(f"{' '.join(cmd)}: exit {run.returncode}\n{run.stderr}", file=sys.stderr)
            return None
        with open(out) as f:
            lines = f.read().splitlines()
    how = " ".join(l.lstrip("# ") for l in lines if l.startswith("#"))
    rows = csv.DictReader(l for l in lines if not l.startswith("#"))
    return {int(r["item"]): (float(r["target_amsl_m"]), float(r["ground_amsl_m"])) for r in rows}, how


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--plan", required=True)
    ap.add_argument("--tlog", required=True)
    ap.add_argument("--dhole", default=os.environ.get("DHOLE", os.path.join(ROOT, "target", "debug", "dhole")))
    ap.add_argument("--spacing", type=int, help="the vehicle's TERRAIN_SPACING, metres (default: what its "
                    "TERRAIN_REPORT says)")
    ap.add_argument("--tolerance-m", type=float, default=0.5,
                    help="largest target - model difference that passes, metres")
    args = ap.parse_args()
    try:
        from pymavlink import mavutil
    except ImportError:
        print("pymavlink is not installed (pip install pymavlink)", file=sys.stderr)
        return 2
    try:
        with open(args.plan) as f:
            plan = json.load(f)
        waypoints = [w for w in plan["waypoints"] if w.get("frame") == 10 and w.get("command") == 16]
    except (OSError, ValueError, KeyError, TypeError) as e:
        print(f"{args.plan}: not a plan.json with terrain-frame waypoints: {e}", file=sys.stderr)
        return 2
    if not waypoints:
        print(f"{args.plan}: no terrain-frame waypoints (plan with [vehicle] alt_ref = \"terrain\")", file=sys.stderr)
        return 2

    try:
        log = mavutil.mavlink_connection(args.tlog)
    except OSError as e:
        print(f"{args.tlog}: {e}", file=sys.stderr)
        return 2
    targets = []          # (lat e7, lon e7, alt AMSL m)
    reached = {}          # seq -> vehicle alt AMSL m
    spacings = collections.Counter()
    alt = None
    armed = False
    pending_in_flight = 0
    unknown_in_flight = 0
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
        elif t == "TERRAIN_REPORT":
            if msg.spacing > 0:
                spacings[msg.spacing] += 1
            if armed:
                pending_in_flight = max(pending_in_flight, msg.pending)
                unknown_in_flight += msg.spacing == 0
                loaded = max(loaded, msg.loaded)

    spacing = args.spacing
    if spacing is None:
        if not spacings:
            print(f"{args.tlog}: no TERRAIN_REPORT gives the vehicle's grid spacing; pass --spacing", file=sys.stderr)
            return 2
        if len(spacings) > 1:
            print(f"note: the vehicle reported grid spacings {dict(spacings)}; judging at the most frequent",
                  file=sys.stderr)
        spacing = spacings.most_common(1)[0][0]
    got = model_targets(args.dhole, args.plan, spacing)
    if got is None:
        return 2
    model, how = got
    print(f"model: {how}")

    diffs, dem_diffs, flown, missing = [], [], [], []
    for w in waypoints:
        lat, lon = round(w["lat"] * 1e7), round(w["lon"] * 1e7)
        if w["index"] not in model:
            print(f"dhole gave no target for waypoint {w['index']}", file=sys.stderr)
            return 2
        want, ground = model[w["index"]]
        hit = next((a for (tl, tn, a) in targets if abs(tl - lat) <= 20 and abs(tn - lon) <= 20), None)
        if hit is None:
            missing.append(w["index"])
            continue
        diffs.append(hit - want)
        dem_diffs.append(hit - (ground + w["alt_terrain"]))
        at = reached.get(w["index"])
        if at is not None:
            flown.append(at - hit)
        print(f"waypoint {w['index']:3}: {w['alt_terrain']:6.1f} m above terrain; target {hit:7.2f} m AMSL, "
              f"model {want:7.2f} m ({hit - want:+5.2f} m), DEM + height {ground + w['alt_terrain']:7.2f} m "
              f"({dem_diffs[-1]:+5.2f} m); vehicle at {'-' if at is None else f'{at:.1f} m'}")

    def med(v):
        return statistics.median(v) if v else float("nan")

    def worst(v):
        return max((abs(d) for d in v), default=float("nan"))

    print(f"{len(diffs)} of {len(waypoints)} terrain-frame waypoints had a target at {spacing} m spacing: "
          f"target - model median {med(diffs):+.2f} m, worst {worst(diffs):.2f} m "
          f"(target - (DEM + height) median {med(dem_diffs):+.2f} m, worst {worst(dem_diffs):.2f} m); "
          f"vehicle - target on reaching them median {med(flown):+.2f} m, worst {worst(flown):.2f} m; "
          f"TERRAIN_REPORT in flight: {unknown_in_flight} without terrain under the vehicle, "
          f"most pending {pending_in_flight}, most loaded {loaded}")
    if missing:
        print(f"no target reported for waypoint(s) {missing}")
    ok = not missing and diffs and worst(diffs) <= args.tolerance_m and unknown_in_flight == 0
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
