#!/usr/bin/env python3
"""Quality experiment of `dhole plan` over many terrain seeds.

Runs the release binary once per (mission, terrain seed), reads each
plan.json, and recomputes independently (pure Python, from the peaks in
plan.json: Eq. 1 terrain and the peak cylinders) the clearance of
- the continuous curve (the cubic B-spline of the control points, every
  0.05 m of arc), and
- the mission legs as flown (straight lines between the flight points of
  the written waypoints, every 0.05 m),
then prints a markdown table per mission.

    benches/flight-quality.py --seeds 1-50 missions/paper.toml missions/paper-mirrored.toml
    benches/flight-quality.py --seeds 1-10 --budget 2000000 missions/paper.toml   # a reference

Options pass through to `dhole plan` (--profile, --algo, --budget). The
required clearance near start and goal follows dhole's rule: within
h_safe metres of arc (or of leg) of an endpoint lower than h_safe, the
endpoint's own clearance; then a ramp of one metre per metre to h_safe.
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
from concurrent.futures import ThreadPoolExecutor

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
BIN = os.path.join(ROOT, "target", "release", "dhole")


def seeds(text):
    out = []
    for part in text.split(","):
        a, _, b = part.partition("-")
        out.extend(range(int(a), int(b or a) + 1))
    return out


def terrain_fn(peaks):
    def h(x, y):
        return sum(
            p["height"] * math.exp(-((x - p["x"]) / p["sigma_x"]) ** 2 - ((y - p["y"]) / p["sigma_y"]) ** 2)
            for p in peaks
        )

    cyl = [(p["x"], p["y"], max(p["sigma_x"], p["sigma_y"]), p["height"]) for p in peaks]

    def top(x, y):
        t = h(x, y)
        for cx, cy, r, ch in cyl:
            if (x - cx) ** 2 + (y - cy) ** 2 < r * r:
                t = max(t, ch)
        return t

    return top


def de_boor(ctrl, u):
    """Clamped uniform cubic B-spline point (degree min(3, n-1))."""
    n = len(ctrl)
    p = min(3, n - 1)
    interior = n - p - 1
    knots = [0.0] * (p + 1) + [i / (interior + 1) for i in range(1, interior + 1)] + [1.0] * (p + 1)
    k = p
    if u >= 1.0:
        k = n - 1
    else:
        while k + 1 < n and knots[k + 1] <= u:
            k += 1
    d = [list(ctrl[j + k - p]) for j in range(p + 1)]
    for r in range(1, p + 1):
        for j in range(p, r - 1, -1):
            lo, hi = knots[j + k - p], knots[j + 1 + k - r]
            a = (u - lo) / (hi - lo) if hi > lo else 0.0
            d[j] = [(1 - a) * d[j - 1][c] + a * d[j][c] for c in range(3)]
    return d[p]


def dense_curve(ctrl, spacing):
    # Refine u until consecutive points are within the spacing.
    m = 2000
    while True:
        pts = [de_boor(ctrl, i / (m - 1)) for i in range(m)]
        gap = max(math.dist(a, b) for a, b in zip(pts, pts[1:]))
        if gap <= spacing or m > 200000:
            return pts
        m = int(m * gap / spacing * 1.1) + 1


def required(s, length, h, c0, c1):
    # dhole's verdict rule (no buffer).
    near = lambda own, d: max(own, 0.0) + max(d - h, 0.0)
    return min(h, near(c0, s), near(c1, length - s))


def worst_shortfall(points, top, h):
    """Largest shortfall below the required clearance over a polyline."""
    c0 = points[0][2] - top(points[0][0], points[0][1])
    c1 = points[-1][2] - top(points[-1][0], points[-1][1])
    arc = [0.0]
    for a, b in zip(points, points[1:]):
        arc.append(arc[-1] + math.dist(a, b))
    length = arc[-1]
    worst, hit = 0.0, False
    for p, s in zip(points[1:-1], arc[1:-1]):
        clear = p[2] - top(p[0], p[1])
        hit |= clear < 0
        worst = max(worst, required(s, length, h, c0, c1) - clear)
    return worst, hit


def flight_points(plan):
    pts = [w["local"] for w in plan["waypoints"] if w.get("local") is not None and w["command"] in (16, 22)]
    # Land: flown at the last altitude to above the land point, then down.
    land = [w["local"] for w in plan["waypoints"] if w["command"] == 21 and w.get("local")]
    if land and pts:
        last = pts[-1]
        if math.hypot(land[0][0] - last[0], land[0][1] - last[1]) > 0.01:
            pts.append([land[0][0], land[0][1], last[2]])
    return pts


def legs_shortfall(plan, top, h, step):
    """Largest shortfall of the straight legs below h_safe; the first and
    last legs are held to min(h_safe, the start's / goal's own clearance),
    as `dhole check` holds them."""
    pts = flight_points(plan)
    own = lambda p: p[2] - top(p[0], p[1])
    worst = 0.0
    for i, (a, b) in enumerate(zip(pts, pts[1:])):
        need = h
        if i == 0:
            need = min(need, own(pts[0]))
        if i == len(pts) - 2:
            need = min(need, own(pts[-1]))
        n = max(1, math.ceil(math.dist(a, b) / step))
        for k in range(n + 1):
            p = [a[c] + (b[c] - a[c]) * k / n for c in range(3)]
            worst = max(worst, need - own(p))
    return worst


def run_one(mission, ts, extra):
    with tempfile.TemporaryDirectory() as d:
        t0 = time.perf_counter()
        r = subprocess.run(
            [BIN, "plan", mission, "--quiet", "--no-render", "--terrain-seed", str(ts), "--out", d] + extra,
            capture_output=True,
            text=True,
        )
        wall = time.perf_counter() - t0
        if r.returncode != 0:
            return {"seed": ts, "rc": r.returncode, "err": r.stderr.strip()}
        plan = json.load(open(os.path.join(d, "plan.json")))
    h = plan["settings"]["h_safe"]
    top = terrain_fn(plan["terrain"]["peaks"])
    ctrl = [plan["start"]] + plan["control_points"] + [plan["goal"]]
    curve = dense_curve(ctrl, 0.05)
    c_short, c_hit = worst_shortfall(curve, top, h)
    mc = plan.get("mission_check") or {}
    l_short = legs_shortfall(plan, top, h, 0.05) if plan.get("waypoints") else float("nan")
    return {
        "seed": ts,
        "rc": 0,
        "wall": wall,
        "length": plan["metrics"]["path_length_m"],
        "straight": plan["metrics"]["straight_line_m"],
        "curve_hit": c_hit,
        "curve_margin": c_short <= 1e-3,
        "curve_short": c_short,
        "dhole_margin": plan["metrics"]["margin_ok"],
        "check_pass": mc.get("passed", False),
        "legs_short": l_short,
        "mission_lift": mc.get("max_lift_m", float("nan")),
        "turnbacks": mc.get("turnbacks_cut", 0),
    }


def report(mission, rows):
    ok = [r for r in rows if r["rc"] == 0]
    bad = [r for r in rows if r["rc"] != 0]
    n = len(ok)
    pct = lambda k: sum(1 for r in ok if k(r))
    print(f"\n### {os.path.basename(mission)}: {len(rows)} terrain seeds {rows[0]['seed']}-{rows[-1]['seed']}\n")
    if bad:
        print(f"refused: {len(bad)} (" + "; ".join(f"seed {r['seed']} rc {r['rc']}: {r['err'][:80]}" for r in bad) + ")\n")
    if not n:
        return
    lengths = [r["length"] for r in ok]
    ratio = [r["length"] / r["straight"] for r in ok]
    print("| measure | value |\n|---|---:|")
    print(f"| curve hits terrain or a cylinder | {pct(lambda r: r['curve_hit'])}/{n} |")
    print(f"| curve keeps h_safe (independent, 0.05 m) | {pct(lambda r: r['curve_margin'])}/{n} |")
    print(f"| plan.json margin_ok agrees | {pct(lambda r: r['curve_margin'] == r['dhole_margin'])}/{n} |")
    print(f"| `dhole check` PASS | {pct(lambda r: r['check_pass'])}/{n} |")
    print(
        f"| PASS but a leg below h_safe by > 1 cm (independent) | "
        f"{pct(lambda r: r['check_pass'] and r['legs_short'] > 0.01)}/{n} |"
    )
    print(f"| mission lift <= 1 m and no turn-back cut | {pct(lambda r: r['mission_lift'] <= 1.0 and r['turnbacks'] == 0)}/{n} |")
    print(f"| largest mission lift | {max(r['mission_lift'] for r in ok):.2f} m |")
    print(f"| median path length | {statistics.median(lengths):.2f} m |")
    print(f"| median length / straight line | {statistics.median(ratio):.4f} |")
    print(f"| worst length / straight line | {max(ratio):.4f} |")
    print(f"| median whole-process time | {statistics.median(r['wall'] for r in ok):.3f} s |")


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("missions", nargs="+")
    ap.add_argument("--seeds", default="1-50", type=seeds)
    ap.add_argument("--jobs", type=int, default=1, help="plans run at once (timings are only fair with 1)")
    ap.add_argument("--csv", help="also write every row to this file")
    args, extra = ap.parse_known_args()
    if not os.path.exists(BIN):
        sys.exit(f"{BIN} not found: run `cargo build --release` first")
    all_rows = []
    for m in args.missions:
        with ThreadPoolExecutor(args.jobs) as ex:
            rows = list(ex.map(lambda s: run_one(m, s, extra), args.seeds))
        report(m, rows)
        all_rows.extend(dict(r, mission=os.path.basename(m)) for r in rows)
    if args.csv:
        keys = sorted({k for r in all_rows for k in r})
        with open(args.csv, "w") as f:
            f.write(",".join(keys) + "\n")
            for r in all_rows:
                f.write(",".join(str(r.get(k, "")) for k in keys) + "\n")


if __name__ == "__main__":
    main()
