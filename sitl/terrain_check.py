#!/usr/bin/env python3
"""Ask an ArduPilot vehicle for its terrain height at given positions.

Sends TERRAIN_CHECK for every position (lines "LAT LON" in degrees on
standard input) and collects the TERRAIN_REPORT the vehicle answers each
with, asking again for those not yet answered (a report with spacing 0
means the vehicle has no data there yet), until every one is answered and
the vehicle reports nothing pending, or the time is up. Prints one JSON
object per position, then one for the last report:

    {"lat": ..., "lon": ..., "spacing": ..., "terrain_height": ..., "pending": ..., "loaded": ...}
    {"final": true, "answered": N, "of": M, "pending": ..., "loaded": ...}

Written with pymavlink only, so that it checks the vehicle independently
of dhole's own MAVLink code. Usage:
    terrain_check.py --connect tcp:127.0.0.1:5762 --timeout 120 < points.txt
"""

import argparse
import json
import sys
import time

from pymavlink import mavutil


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--connect", required=True)
    ap.add_argument("--timeout", type=float, default=120.0)
    args = ap.parse_args()
    points = []
    for line in sys.stdin:
        parts = line.split()
        if len(parts) >= 2:
            points.append((int(round(float(parts[0]) * 1e7)), int(round(float(parts[1]) * 1e7))))
    deadline = time.time() + args.timeout
    conn = None
    while conn is None:
        try:
            conn = mavutil.mavlink_connection(args.connect, source_system=250, source_component=190)
        except OSError:
            if time.time() > deadline:
                raise
            time.sleep(0.2)
    if conn.wait_heartbeat(timeout=max(1.0, deadline - time.time())) is None:
        print(json.dumps({"final": True, "error": "no heartbeat"}))
        return 3
    answers = {}
    last = None
    next_send = 0.0
    while time.time() < deadline:
        done = len(answers) == len(points)
        if time.time() >= next_send:
            todo = [p for p in points if p not in answers] or points[:1]
            for lat, lon in todo:
                conn.mav.terrain_check_send(lat, lon)
            next_send = time.time() + 1.0
        msg = conn.recv_match(type="TERRAIN_REPORT", blocking=True, timeout=0.2)
        if msg is None:
            continue
        last = msg
        key = (msg.lat, msg.lon)
        if key in points and msg.spacing != 0:
            answers[key] = msg
        if done and msg.pending == 0:
            break
    for p in points:
        m = answers.get(p)
        row = {"lat": p[0], "lon": p[1], "spacing": 0}
        if m is not None:
            row.update(spacing=m.spacing, terrain_height=m.terrain_height,
                       pending=m.pending, loaded=m.loaded)
        print(json.dumps(row))
    print(json.dumps({
        "final": True,
        "answered": len(answers),
        "of": len(points),
        "pending": None if last is None else last.pending,
        "loaded": None if last is None else last.loaded,
    }))
    return 0


if __name__ == "__main__":
    sys.exit(main())
