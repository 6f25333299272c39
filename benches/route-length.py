#!/usr/bin/env python3
"""Time and memory of `dhole plan` against route length over DEM ground.

    cargo build --release
    benches/route-length.py [--set tiles|jacksboro] [--km 2,10,30,60] [--runs 3]
                            [--bearing DEG] [--alt-ref relative|amsl|terrain]

--set tiles (the default): routes over a folder of two SYNTHETIC SRTM 3"
tiles (N36W085 and N36W084, written by missions/dem/make_tiles_3s.py with
--tile-seed into --tiles-dir unless they are there already), centred on
the tiles' shared edge at 36.5 N, 84 W and running at --bearing degrees
(clockwise from north), so every route is a diagonal and the longer ones
cross from one tile into the other.
--set jacksboro: diagonals across missions/dem/jacksboro.tif (real SRTM,
the set the code was developed on), centred on the tile.

Each route is planned once for its outcome (exit code, control points,
samples, mission items, path length) and then timed as a whole process:
medians of --runs runs after a warm-up, CPU time and peak memory from the
operating system's accounting of the finished process (release build).
Prints a Markdown table.
"""

import argparse
import json
import math
import os
import statistics
import subprocess
import sys
import tempfile
import time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))

MISSION = """name = "route-{km}km"
start = {{ lat = {lat0:.6f}, lon = {lon0:.6f}, agl = 30.0 }}
goal = {{ lat = {lat1:.6f}, lon = {lon1:.6f}, agl = 30.0 }}

[terrain]
dem = "{dem}"
margin = 500.0

[planner]
h_safe = 30.0
seed = {seed}

[vehicle]
cruise_speed = 12.0
max_climb_rate = 5.0
max_descent_rate = 3.0
max_alt_above_home = 1500.0
alt_ref = "{alt_ref}"
"""


def endpoints(mid, bearing_deg, km):
    """Start and goal `km` apart through `mid` (lat, lon) on a bearing."""
    b = math.radians(bearing_deg)
    half = km * 500.0
    dn, de = half * math.cos(b), half * math.sin(b)
    lat_m = 111_132.0
    lon_m = 111_320.0 * math.cos(math.radians(mid[0]))
    return (
        (mid[0] - dn / lat_m, mid[1] - de / lon_m),
        (mid[0] + dn / lat_m, mid[1] + de / lon_m),
    )


def bench(cmd, runs):
    """Medians over `runs` runs (after one warm-up) of the process's CPU
    time (user + system), wall time and peak resident memory, as the
    operating system accounts the finished child (os.wait4)."""
    cpu, wall, peak = [], [], []
    for i in range(runs + 1):
        t0 = time.monotonic()
        p = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        _, _, ru = os.wait4(p.pid, 0)
        if i == 0:
            continue
        wall.append(time.monotonic() - t0)
        cpu.append(ru.ru_utime + ru.ru_stime)
        peak.append(ru.ru_maxrss / 1024.0)  # KiB on Linux
    return {
        "cpu s": statistics.median(cpu),
        "wall s": statistics.median(wall),
        "peak MiB": statistics.median(peak),
    }


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--set", choices=["tiles", "jacksboro"], default="tiles")
    ap.add_argument("--km", default="2,10,30,60")
    ap.add_argument("--runs", type=int, default=3)
    ap.add_argument("--bearing", type=float, default=60.0)
    ap.add_argument("--seed", type=int, default=1, help="optimizer seed")
    ap.add_argument("--alt-ref", choices=["relative", "amsl", "terrain"], default="relative",
                    help="the mission's altitude frame ([vehicle] alt_ref)")
    ap.add_argument("--tile-seed", type=int, default=7)
    ap.add_argument("--tiles-dir", default=os.path.join(tempfile.gettempdir(), "dhole-tiles-3s"))
    ap.add_argument("--dhole", default=os.path.join(ROOT, "target", "release", "dhole"))
    args = ap.parse_args()

    if args.set == "tiles":
        tiles = os.path.join(args.tiles_dir, f"seed{args.tile_seed}")
        if not all(os.path.exists(os.path.join(tiles, t)) for t in ("N36W085.hgt", "N36W084.hgt")):
            subprocess.run(
                [sys.executable, os.path.join(ROOT, "missions", "dem", "make_tiles_3s.py"), tiles,
                 "--seed", str(args.tile_seed)],
                check=True,
            )
        dem, mid = tiles + "/", (36.5, -84.0)
    else:
        dem, mid = os.path.join(ROOT, "missions", "dem", "jacksboro.tif"), (36.5895, -84.2458)

    print(f"set {args.set}, bearing {args.bearing} deg, optimizer seed {args.seed}, alt_ref {args.alt_ref}, "
          f"{args.runs} timed runs each (medians), {args.dhole}")
    print()
    print("| route | exit | control points | samples | mission items | path | CPU | wall | peak memory |")
    print("| --- | --- | --- | --- | --- | --- | --- | --- | --- |")
    with tempfile.TemporaryDirectory() as tmp:
        for km in [float(k) for k in args.km.split(",")]:
            (lat0, lon0), (lat1, lon1) = endpoints(mid, args.bearing, km)
            mission = os.path.join(tmp, f"r{km:g}.toml")
            with open(mission, "w") as f:
                f.write(MISSION.format(km=f"{km:g}", lat0=lat0, lon0=lon0, lat1=lat1, lon1=lon1,
                                       dem=dem, seed=args.seed, alt_ref=args.alt_ref))
            out = os.path.join(tmp, f"o{km:g}")
            cmd = [args.dhole, "plan", mission, "--quiet", "--out", out]
            r = subprocess.run(cmd, capture_output=True, text=True)
            cps = samples = items = path = "-"
            try:
                with open(os.path.join(out, "plan.json")) as f:
                    rec = json.load(f)
                cps = len(rec["control_points"])
                samples = rec.get("settings", {}).get("samples", rec.get("samples", "-"))
                path = f"{rec['metrics']['path_length_m'] / 1000:.1f} km"
                with open(os.path.join(out, "mission.plan")) as f:
                    items = len(json.load(f)["mission"]["items"])
            except (OSError, KeyError, ValueError):
                pass
            if r.returncode != 0:
                print(f"  {km:g} km: exit {r.returncode}: {r.stderr.strip().splitlines()[:1]}",
                      file=sys.stderr)
            fig = bench(cmd, args.runs)
            print(f"| {km:g} km | {r.returncode} | {cps} | {samples} | {items} | {path} | "
                  f"{fig['cpu s']:.2f} s | {fig['wall s']:.2f} s | {fig['peak MiB']:.0f} MiB |")
            sys.stdout.flush()


if __name__ == "__main__":
    main()
