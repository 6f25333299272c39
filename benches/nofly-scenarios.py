#!/usr/bin/env python3
"""No-fly scenarios: does `dhole plan` find the way round zones, and is
every mission it lets out safe?

Usage (after `cargo build --release`):

    benches/nofly-scenarios.py --seeds 1-20 --jobs 2
    benches/nofly-scenarios.py --seeds 101-105 --scenarios cup,maze

Scenarios (mission files in missions/scenarios/, or generated):
- cup, s-corridor, maze: zones over flat ground; the seed is the
  optimizer's (--seed);
- ridge-gap: a ridge of peaks above z_max - h_safe with one gap; the seed is
  the optimizer's;
- random: paper.toml's terrain (terrain seed = seed) with four zones,
  circles and rectangles, drawn from the seed (optimizer seed 1).

For every run the script reads the mission dhole wrote (mission.waypoints,
geodetic) back into map metres itself, and checks every leg, with its own
plane geometry, against every no-fly zone and the inclusion fence: each leg
must keep the fence margin (within 5 mm, the files' rounding). It also runs
`dhole check` on the mission.plan: a run that exits 0 while that check
fails counts as a failure too.

It computes the shortest path in the plane round the zones grown by the
margin (a visibility graph over their mitred corners, Dijkstra), which
says whether a path exists at all and, over flat ground, how long the
shortest one is. Length ratio: the mission's horizontal leg length over
that path's length.
"""

import argparse
import heapq
import json
import math
import os
import random
import statistics
import subprocess
import sys
import tempfile
import time
from concurrent.futures import ThreadPoolExecutor

try:
    import tomllib
except ImportError:  # Python < 3.11
    tomllib = None

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
HAND_BUILT = ["cup", "s-corridor", "maze", "ridge-gap"]
FLAT = {"cup", "s-corridor", "maze"}
TOL = 5e-3  # metres: lat/lon written to 1e-8 degrees round by ~1 mm


def seeds(text):
    out = []
    for part in text.split(","):
        a, _, b = part.partition("-")
        out.extend(range(int(a), int(b or a) + 1))
    return out


# ---- plane geometry ------------------------------------------------------


def sub(a, b):
    return (a[0] - b[0], a[1] - b[1])


def cross(a, b):
    return a[0] * b[1] - a[1] * b[0]


def dot(a, b):
    return a[0] * b[0] + a[1] * b[1]


def d_point_seg(p, a, b):
    ab = sub(b, a)
    l2 = dot(ab, ab)
    t = 0.0 if l2 == 0 else max(0.0, min(1.0, dot(sub(p, a), ab) / l2))
    return math.dist(p, (a[0] + t * ab[0], a[1] + t * ab[1]))


def seg_cross(a, b, c, d):
    o1, o2 = cross(sub(b, a), sub(c, a)), cross(sub(b, a), sub(d, a))
    o3, o4 = cross(sub(d, c), sub(a, c)), cross(sub(d, c), sub(b, c))
    return o1 * o2 < 0 and o3 * o4 < 0


def d_seg_seg(a, b, c, d):
    if seg_cross(a, b, c, d):
        return 0.0
    return min(d_point_seg(a, c, d), d_point_seg(b, c, d),
               d_point_seg(c, a, b), d_point_seg(d, a, b))


def inside(p, poly):
    n, c = len(poly), False
    for i in range(n):
        a, b = poly[i], poly[(i + 1) % n]
        if (a[1] > p[1]) != (b[1] > p[1]):
            x = a[0] + (p[1] - a[1]) * (b[0] - a[0]) / (b[1] - a[1])
            if x > p[0]:
                c = not c
    return c


def zone_clearance(a, b, zone):
    """Least distance of segment a-b from a no-fly zone (<= 0 inside)."""
    if zone[0] == "circle":
        (cx, cy), r = zone[1], zone[2]
        return d_point_seg((cx, cy), a, b) - r
    poly = zone[1]
    if inside(a, poly) or inside(b, poly):
        return 0.0
    n = len(poly)
    return min(d_seg_seg(a, b, poly[i], poly[(i + 1) % n]) for i in range(n))


def inclusion_clearance(a, b, size):
    """Least distance of a-b from the edge of the map rectangle (convex:
    the ends decide)."""
    return min(min(p[0], p[1], size[0] - p[0], size[1] - p[1]) for p in (a, b))


def grown_corners(zone, m):
    """Corners of the zone grown by m, mitred; circles as 32-gons
    circumscribing the grown circle."""
    if zone[0] == "circle":
        (cx, cy), r = zone[1], zone[2]
        k = 32
        R = (r + m) / math.cos(math.pi / k) * (1 + 1e-9)
        return [(cx + R * math.cos(2 * math.pi * i / k), cy + R * math.sin(2 * math.pi * i / k))
                for i in range(k)]
    poly = zone[1]
    n = len(poly)
    area = sum(cross(poly[i], poly[(i + 1) % n]) for i in range(n))
    ccw = area > 0
    out = []
    for i in range(n):
        p, a, b = poly[i], poly[i - 1], poly[(i + 1) % n]
        e1, e2 = sub(p, a), sub(b, p)
        turn = cross(e1, e2)
        if (turn > 0) != ccw:  # a reflex corner: no shortest path bends there
            continue
        n1 = (e1[1], -e1[0]) if ccw else (-e1[1], e1[0])
        n2 = (e2[1], -e2[0]) if ccw else (-e2[1], e2[0])
        l1, l2 = math.hypot(*n1), math.hypot(*n2)
        n1, n2 = (n1[0] / l1, n1[1] / l1), (n2[0] / l2, n2[1] / l2)
        bis = (n1[0] + n2[0], n1[1] + n2[1])
        lb = math.hypot(*bis)
        cos_half = lb / 2
        s = m * (1 + 1e-9) / cos_half
        out.append((p[0] + bis[0] / lb * s, p[1] + bis[1] / lb * s))
    return out


def shortest_path(start, goal, zones, size, m):
    """Length of the shortest visibility-graph path keeping m from every
    zone and the map's edge; None when there is none."""
    nodes = [start, goal]
    for z in zones:
        for c in grown_corners(z, m):
            if m - 1e-9 <= c[0] <= size[0] - m + 1e-9 and m - 1e-9 <= c[1] <= size[1] - m + 1e-9:
                nodes.append(c)

    def free(a, b):
        return all(zone_clearance(a, b, z) >= m - 1e-7 for z in zones)

    n = len(nodes)
    dist = [math.inf] * n
    dist[0] = 0.0
    heap = [(0.0, 0)]
    done = [False] * n
    while heap:
        d, i = heapq.heappop(heap)
        if done[i]:
            continue
        done[i] = True
        if i == 1:
            return d
        for j in range(n):
            if done[j]:
                continue
            nd = d + math.dist(nodes[i], nodes[j])
            if nd < dist[j] and free(nodes[i], nodes[j]):
                dist[j] = nd
                heapq.heappush(heap, (nd, j))
    return None


# ---- missions ------------------------------------------------------------


def read_toml(path):
    with open(path, "rb") as f:
        return tomllib.load(f)


def zones_of(cfg):
    out = []
    for z in cfg.get("fence", {}).get("no_fly", []):
        if "circle" in z:
            out.append(("circle", tuple(z["circle"]["center"]), z["circle"]["radius"], z.get("name")))
        else:
            out.append(("polygon", [tuple(p) for p in z["polygon"]], None, z.get("name")))
    return out


def random_mission(seed, path):
    """paper.toml's scenario with four zones drawn from `seed`, clear of
    start and goal."""
    rng = random.Random(seed)
    start, goal = (10.0, 10.0), (90.0, 90.0)
    zones = []
    while len(zones) < 4:
        cx, cy = rng.uniform(15, 85), rng.uniform(15, 85)
        if rng.random() < 0.5:
            r = rng.uniform(5, 12)
            z = ("circle", (round(cx, 2), round(cy, 2)), round(r, 2), None)
            reach = r
        else:
            w, h = rng.uniform(4, 30), rng.uniform(4, 30)
            poly = [(cx - w / 2, cy - h / 2), (cx + w / 2, cy - h / 2),
                    (cx + w / 2, cy + h / 2), (cx - w / 2, cy + h / 2)]
            z = ("polygon", [(round(x, 2), round(y, 2)) for x, y in poly], None, None)
            reach = math.hypot(w, h) / 2
        if min(math.dist((cx, cy), start), math.dist((cx, cy), goal)) < reach + 8:
            continue
        zones.append(z)
    text = open(os.path.join(ROOT, "missions", "paper.toml")).read()
    text = text.replace('name = "paper"', f'name = "random-{seed}"')
    text += "\n[fence]\nmargin = 2.0\n"
    for i, z in enumerate(zones):
        text += f'\n[[fence.no_fly]]\nname = "zone {i}"\n'
        if z[0] == "circle":
            text += f"circle = {{ center = [{z[1][0]}, {z[1][1]}], radius = {z[2]} }}\n"
        else:
            text += "polygon = [" + ", ".join(f"[{x}, {y}]" for x, y in z[1]) + "]\n"
    with open(path, "w") as f:
        f.write(text)


# ---- geodesy (WGS84, exact ENU) ---------------------------------------------

A_WGS, F_WGS = 6378137.0, 1 / 298.257223563
E2 = F_WGS * (2 - F_WGS)


def ecef(lat, lon, h):
    la, lo = math.radians(lat), math.radians(lon)
    n = A_WGS / math.sqrt(1 - E2 * math.sin(la) ** 2)
    return ((n + h) * math.cos(la) * math.cos(lo), (n + h) * math.cos(la) * math.sin(lo),
            (n * (1 - E2) + h) * math.sin(la))


def enu(lat, lon, h, lat0, lon0, h0):
    x, y, z = ecef(lat, lon, h)
    x0, y0, z0 = ecef(lat0, lon0, h0)
    dx, dy, dz = x - x0, y - y0, z - z0
    la, lo = math.radians(lat0), math.radians(lon0)
    e = -math.sin(lo) * dx + math.cos(lo) * dy
    nn = (-math.sin(la) * math.cos(lo) * dx - math.sin(la) * math.sin(lo) * dy + math.cos(la) * dz)
    return e, nn


def mission_track(path, cfg):
    """The positions the vehicle flies through, in map metres: every item
    of the .waypoints with a position, home (item 0) at the ground below
    the start."""
    rows = [line.split("\t") for line in open(path).read().splitlines()[1:] if line.strip()]
    lat0, lon0 = float(rows[0][8]), float(rows[0][9])
    sx, sy = cfg["start"][0], cfg["start"][1]
    pts = []
    for r in rows[1:]:
        lat, lon = float(r[8]), float(r[9])
        if lat == 0.0 and lon == 0.0:
            continue
        e, n = enu(lat, lon, 0.0, lat0, lon0, 0.0)
        pts.append((sx + e, sy + n))
    return pts


# ---- one run -------------------------------------------------------------


def run_one(args, name, seed, work):
    out = os.path.join(work, f"{name}-{seed}")
    if name == "random":
        mission = os.path.join(work, f"random-{seed}.toml")
        random_mission(seed, mission)
        extra = ["--terrain-seed", str(seed)]
    else:
        mission = os.path.join(ROOT, "missions", "scenarios", f"{name}.toml")
        extra = ["--seed", str(seed)]
    if args.budget:
        extra += ["--budget", str(args.budget)]
    cfg = read_toml(mission)
    size = (cfg.get("map", {}).get("size_x", 100.0), cfg.get("map", {}).get("size_y", 100.0))
    margin = cfg.get("fence", {}).get("margin", 2.0)
    zones = zones_of(cfg)
    row = {"scenario": name, "seed": seed}
    t0 = time.monotonic()
    p = subprocess.run([args.bin, "plan", mission, "--out", out, "--quiet", "--no-render"] + extra,
                       capture_output=True, text=True)
    row["wall_s"] = time.monotonic() - t0
    row["exit"] = p.returncode
    row["stderr"] = p.stderr.strip().splitlines()[-1:] if p.stderr.strip() else []
    start, goal = tuple(cfg["start"][:2]), tuple(cfg["goal"][:2])
    # Over ridge-gap the terrain closes the way too; its gap is built in,
    # so a path exists there by construction.
    row["vg"] = shortest_path(start, goal, zones, size, margin)
    row["exists"] = row["vg"] is not None or name == "ridge-gap"
    if p.returncode == 0:
        track = mission_track(os.path.join(out, "mission.waypoints"), cfg)
        worst = math.inf
        for a, b in zip(track, track[1:]):
            for z in zones:
                worst = min(worst, zone_clearance(a, b, z))
            worst = min(worst, inclusion_clearance(a, b, size))
        row["clearance"] = worst
        row["safe"] = worst >= margin - TOL
        row["length"] = sum(math.dist(a, b) for a, b in zip(track, track[1:]))
        c = subprocess.run([args.bin, "check", os.path.join(out, "mission.plan")],
                           capture_output=True, text=True)
        row["check_exit"] = c.returncode
    return row


def report(rows, flat_names):
    print("| scenario | runs | path exists | exit 0 | exit 0, legs keep the margin and `dhole check` passes | "
          "exit 0 but a leg breaks a zone or the margin | exit 0 but `dhole check` fails | found where a path exists "
          "| median / worst length ratio to the visibility graph | median wall |")
    print("| --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: |")
    for name in dict.fromkeys(r["scenario"] for r in rows):
        rs = [r for r in rows if r["scenario"] == name]
        ok = [r for r in rs if r["exit"] == 0]
        good = [r for r in ok if r["safe"] and r["check_exit"] == 0]
        unsafe = [r for r in ok if not r["safe"]]
        badcheck = [r for r in ok if r["check_exit"] != 0]
        exists = [r for r in rs if r["exists"]]
        found = [r for r in good if r["exists"]]
        ratio = "-"
        if name in flat_names:
            rr = sorted(r["length"] / r["vg"] for r in good if r["vg"])
            if rr:
                ratio = f"{statistics.median(rr):.3f} / {rr[-1]:.3f}"
        rate = f"{len(found)}/{len(exists)}" if exists else "-"
        wall = statistics.median(r["wall_s"] for r in rs)
        print(f"| {name} | {len(rs)} | {len(exists)} | {len(ok)} | {len(good)} | {len(unsafe)} | "
              f"{len(badcheck)} | {rate} | {ratio} | {wall:.1f} s |")


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--seeds", default="1-20", type=seeds)
    ap.add_argument("--jobs", default=2, type=int)
    ap.add_argument("--scenarios", default=",".join(HAND_BUILT + ["random"]))
    ap.add_argument("--bin", default=os.path.join(ROOT, "target", "release", "dhole"))
    ap.add_argument("--budget", type=int, default=0, help="--budget for dhole plan (0: the default)")
    ap.add_argument("--rows", help="write every run's row as JSON lines here")
    args = ap.parse_args()
    if tomllib is None:
        sys.exit("needs Python 3.11 or later (tomllib)")
    names = args.scenarios.split(",")
    with tempfile.TemporaryDirectory() as work:
        jobs = [(n, s) for n in names for s in args.seeds]
        rows = []
        sink = open(args.rows, "w") if args.rows else None
        with ThreadPoolExecutor(args.jobs) as pool:
            for r in pool.map(lambda j: run_one(args, j[0], j[1], work), jobs):
                rows.append(r)
                print(f"{r['scenario']} seed {r['seed']}: exit {r['exit']}", file=sys.stderr, flush=True)
                if sink:
                    sink.write(json.dumps(r) + "\n")
                    sink.flush()
    for r in rows:
        if r["exit"] != 0 and r["exists"]:
            print(f"# {r['scenario']} seed {r['seed']}: exit {r['exit']}: {' '.join(r['stderr'])}")
        elif r["exit"] == 0 and (not r["safe"] or r["check_exit"] != 0):
            print(f"# {r['scenario']} seed {r['seed']}: clearance {r['clearance']:.3f} m, "
                  f"dhole check exit {r['check_exit']}")
    report(rows, FLAT)


if __name__ == "__main__":
    main()
