#!/usr/bin/env python3
"""The AGL band's acceptance figures over a DEM, checked independently.

For ROUTES random start-goal pairs (2-40 km apart, 30 m above the ground)
over a GeoTIFF DEM (default missions/dem/jacksboro.tif), write a mission
file, run `dhole plan` on it and then:

- read the DEM itself (a TIFF reader written here: strips, uncompressed or
  Deflate, with or without the horizontal predictor, int16/float32) and
  walk every leg of mission.waypoints as the autopilot flies it (a vertical
  takeoff, straight legs between positioned items with the altitude
  interpolated along them, the horizontal leg to above the landing point),
  sampling the height above the DEM every metre: each leg must stay between
  h_safe and max_agl (a tolerance of 0.1 m), or `dhole plan` must have
  refused with exit 1 and named the place;
- plan the same route in the terrain frame (`[vehicle] alt_ref =
  "terrain"`, which judges and repairs the legs as ArduPilot flies them
  over its terrain grid) and compare each terrain-frame waypoint's height
  above terrain with its AMSL altitude (from plan.json) less the DEM
  there (within 1 m); a terrain-frame plan may also be refused with exit
  1 naming the place.

Prints one line per route and a summary; exit status 1 when any route
breaks the band silently or a terrain height is off by more than 1 m.

    benches/agl-band.py --seed 2 --routes 20          # the reported set
    benches/agl-band.py --seed 1 --routes 20          # the tuning set
    benches/agl-band.py --dem feet.tif --seed 2       # another DEM

Needs only the Python standard library and a built dhole (DHOLE_BIN, else
target/release/dhole).
"""

import argparse
import json
import math
import os
import random
import struct
import subprocess
import sys
import tempfile
import time
import zlib

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


# ---------------------------------------------------------------- DEM ----

class Dem:
    """A one-band geographic GeoTIFF in strips, read by hand."""

    def __init__(self, path):
        with open(path, "rb") as f:
            b = f.read()
        order = {b"II": "<", b"MM": ">"}[b[:2]]
        (magic,) = struct.unpack(order + "H", b[2:4])
        assert magic == 42, "classic TIFF only"
        (ifd,) = struct.unpack(order + "I", b[4:8])
        (n,) = struct.unpack(order + "H", b[ifd:ifd + 2])
        sizes = {1: 1, 2: 1, 3: 2, 4: 4, 5: 8, 11: 4, 12: 8, 16: 8}
        codes = {1: "B", 2: "c", 3: "H", 4: "I", 11: "f", 12: "d", 16: "Q"}
        tags = {}
        for k in range(n):
            e = ifd + 2 + 12 * k
            tag, typ, count = struct.unpack(order + "HHI", b[e:e + 8])
            size = sizes[typ] * count
            if size <= 4:
                data = b[e + 8:e + 8 + size]
            else:
                (off,) = struct.unpack(order + "I", b[e + 8:e + 12])
                data = b[off:off + size]
            if typ == 2:
                tags[tag] = data.rstrip(b"\0").decode()
            elif typ == 5:
                v = struct.unpack(order + "%dI" % (2 * count), data)
                tags[tag] = [v[2 * i] / v[2 * i + 1] for i in range(count)]
            else:
                tags[tag] = list(struct.unpack(order + codes[typ] * count, data))
        self.cols, self.rows = tags[256][0], tags[257][0]
        bits, fmt = tags[258][0], tags.get(339, [1])[0]
        comp, pred = tags.get(259, [1])[0], tags.get(317, [1])[0]
        rps = tags.get(278, [self.rows])[0]
        assert tags.get(322) is None, "strips only"
        kind = {(16, 1): "H", (16, 2): "h", (32, 3): "f", (32, 2): "i", (64, 3): "d"}[(bits, fmt)]
        width = bits // 8
        raw = bytearray()
        for off, cnt in zip(tags[273], tags[279]):
            chunk = b[off:off + cnt]
            if comp in (8, 32946):
                chunk = zlib.decompress(chunk)
            elif comp != 1:
                raise SystemExit("%s: compression %d not read by this script" % (path, comp))
            raw += chunk
        vals = list(struct.unpack(order + kind * (self.cols * self.rows),
                                  bytes(raw[:width * self.cols * self.rows])))
        if pred == 2:
            mod = 1 << bits
            for r in range(self.rows):
                base = r * self.cols
                for c in range(1, self.cols):
                    v = vals[base + c] + vals[base + c - 1]
                    if kind == "h":
                        v = (v + 32768) % mod - 32768
                    elif kind == "H":
                        v %= mod
                    vals[base + c] = v
        keys = tags[34735]
        geokeys = {keys[4 + 4 * i]: keys[7 + 4 * i] for i in range(keys[3]) if keys[5 + 4 * i] == 0}
        unit = geokeys.get(4099, 9001)
        scale = {9001: 1.0, 9002: 0.3048, 9003: 1200.0 / 3937.0}[unit]
        nodata = float(tags[42113]) if 42113 in tags else None
        self.z = [None if (nodata is not None and v == nodata) or v != v else v * scale for v in vals]
        sx, sy = tags[33550][0], tags[33550][1]
        i, j, _, x, y, _ = tags[33922][:6]
        half = 0.0 if geokeys.get(1025, 1) == 2 else 0.5
        self.lon0 = x - i * sx + half * sx
        self.lat0 = y + j * sy - half * sy
        self.dlon, self.dlat = sx, -sy

    def extent(self):
        lat1 = self.lat0 + (self.rows - 1) * self.dlat
        lon1 = self.lon0 + (self.cols - 1) * self.dlon
        return min(self.lat0, lat1), max(self.lat0, lat1), self.lon0, lon1

    def height(self, lat, lon):
        fx = (lon - self.lon0) / self.dlon
        fy = (lat - self.lat0) / self.dlat
        i = min(max(int(math.floor(fx)), 0), self.cols - 2)
        j = min(max(int(math.floor(fy)), 0), self.rows - 2)
        tx, ty = fx - i, fy - j
        at = lambda c, r: self.z[r * self.cols + c]
        h = 0.0
        for w, v in (((1 - tx) * (1 - ty), at(i, j)), (tx * (1 - ty), at(i + 1, j)),
                     ((1 - tx) * ty, at(i, j + 1)), (tx * ty, at(i + 1, j + 1))):
            if w > 0:
                if v is None:
                    return float("nan")
                h += w * v
        return h


# ----------------------------------------------------------- missions ----

def read_wpl(path):
    """(home AMSL, [(frame, command, lat, lon, alt)]) of a QGC WPL 110 file."""
    with open(path) as f:
        lines = [l.split("\t") for l in f.read().splitlines()[1:] if l.strip()]
    items = [(int(l[2]), int(l[3]), float(l[8]), float(l[9]), float(l[10])) for l in lines]
    home = items[0]
    return home, items[1:]


def legs(home, items):
    """The flight points [(item, lat, lon, amsl)] as the autopilot flies them."""
    pts = []
    for k, (frame, cmd, lat, lon, alt) in enumerate(items, start=1):
        if frame == 3:
            amsl = home[4] + alt
        elif frame == 0:
            amsl = alt
        else:
            raise SystemExit("frame %d in a relative/AMSL export" % frame)
        if cmd == 22:
            if lat == 0 and lon == 0:
                lat, lon = home[2], home[3]
            pts.append((k, lat, lon, amsl))
        elif cmd == 16:
            pts.append((k, lat, lon, amsl))
        elif cmd == 21 and pts:
            pts.append((k, lat, lon, pts[-1][3]))
    return pts


def walk(dem, pts, step_m=1.0):
    """Per leg: (item, lowest AGL, highest AGL, where the highest is)."""
    out = []
    for a, b in zip(pts, pts[1:]):
        dn = (b[1] - a[1]) * 111_320.0
        de = (b[2] - a[2]) * 111_320.0 * math.cos(math.radians(a[1]))
        n = max(1, int(math.ceil(math.hypot(dn, de) / step_m)))
        lo, hi, where = float("inf"), float("-inf"), None
        for k in range(n + 1):
            t = k / n
            lat, lon = a[1] + t * (b[1] - a[1]), a[2] + t * (b[2] - a[2])
            agl = a[3] + t * (b[3] - a[3]) - dem.height(lat, lon)
            lo = min(lo, agl)
            if agl > hi:
                hi, where = agl, (lat, lon)
        out.append((b[0], lo, hi, where))
    return out


def routes(dem, count, seed, inset_m=700.0):
    """`count` start-goal pairs 2-40 km apart inside the DEM, from `seed`."""
    rng = random.Random(seed)
    lat0, lat1, lon0, lon1 = dem.extent()
    dlat = inset_m / 111_320.0
    dlon = inset_m / (111_320.0 * math.cos(math.radians((lat0 + lat1) / 2)))
    out = []
    while len(out) < count:
        a = (rng.uniform(lat0 + dlat, lat1 - dlat), rng.uniform(lon0 + dlon, lon1 - dlon))
        b = (rng.uniform(lat0 + dlat, lat1 - dlat), rng.uniform(lon0 + dlon, lon1 - dlon))
        d = math.hypot((b[0] - a[0]) * 111_320.0,
                       (b[1] - a[1]) * 111_320.0 * math.cos(math.radians(a[0])))
        if 2000.0 <= d <= 40_000.0:
            out.append((a, b, d))
    return out


MISSION = """name = "route"
start = {{ lat = {a[0]:.6f}, lon = {a[1]:.6f}, agl = 30.0 }}
goal = {{ lat = {b[0]:.6f}, lon = {b[1]:.6f}, agl = 30.0 }}

[terrain]
dem = "{dem}"
margin = 500.0

[planner]
h_safe = 30.0
d_min = 50.0
seed = 1
{extra}
[vehicle]
cruise_speed = 12.0
max_climb_rate = 5.0
max_descent_rate = 3.0
max_alt_above_home = 1100.0
"""


def run(cmd):
    """(exit code, stdout+stderr, wall seconds, max RSS MiB) of a command."""
    t0 = time.monotonic()
    p = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT)
    out = p.stdout.read().decode(errors="replace")
    _, status, ru = os.wait4(p.pid, 0)
    p.returncode = os.waitstatus_to_exitcode(status)
    return p.returncode, out, time.monotonic() - t0, ru.ru_maxrss / 1024.0


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--dem", default=os.path.join(ROOT, "missions/dem/jacksboro.tif"))
    ap.add_argument("--seed", type=int, default=2)
    ap.add_argument("--routes", type=int, default=20)
    ap.add_argument("--max-agl", type=float, default=120.0)
    ap.add_argument("--h-safe", type=float, default=30.0)
    ap.add_argument("--keep", help="directory to keep the missions and plans in")
    args = ap.parse_args()
    dhole = os.environ.get("DHOLE_BIN", os.path.join(ROOT, "target/release/dhole"))
    dem = Dem(args.dem)
    work = args.keep or tempfile.mkdtemp(prefix="agl-band-")
    os.makedirs(work, exist_ok=True)
    extra = "" if args.max_agl == 120.0 else "max_agl = %r\n" % args.max_agl
    bad = 0
    refused = 0
    trefused = 0
    print("route  km     exit  s     MiB   legs  min AGL  max AGL  terrain-frame max err")
    for k, (a, b, d) in enumerate(routes(dem, args.routes, args.seed)):
        m = os.path.join(work, "route%02d.toml" % k)
        with open(m, "w") as f:
            f.write(MISSION.format(a=a, b=b, dem=os.path.abspath(args.dem), extra=extra))
        out = os.path.join(work, "route%02d" % k)
        code, text, secs, mib = run([dhole, "plan", m, "--quiet", "--no-render", "--out", out])
        wpl = os.path.join(out, "mission.waypoints")
        if code != 0 or not os.path.exists(wpl):
            named = "lat" in text and "lon" in text
            ok = code == 1 and named
            refused += 1
            bad += not ok
            line = text.strip().splitlines()[-1] if text.strip() else ""
            print("%5d %5.1f  %4d %5.2f %5.0f  refused%s: %s" % (
                k, d / 1000, code, secs, mib, "" if ok else " (NOT as exit 1 naming the place)", line[:200]))
            continue
        home, items = read_wpl(wpl)
        walked = walk(dem, legs(home, items))
        lo = min(w[1] for w in walked)
        hi = max(w[2] for w in walked)
        breaks = [w for w in walked if w[1] < args.h_safe - 0.1 or w[2] > args.max_agl + 0.1]
        failed = "FAIL" in text or "fails its check" in text
        # The terrain frame: the same route planned with heights above terrain.
        tm = os.path.join(work, "route%02d-terrain.toml" % k)
        with open(tm, "w") as f:
            f.write(MISSION.format(a=a, b=b, dem=os.path.abspath(args.dem), extra=extra)
                    .replace("[vehicle]\n", "[vehicle]\nalt_ref = \"terrain\"\n"))
        tout = os.path.join(work, "route%02d-terrain" % k)
        tcode, ttext, _, _ = run([dhole, "plan", tm, "--quiet", "--no-render", "--out", tout])
        err = float("nan")
        t_refused = tcode == 1 and "lat" in ttext and "lon" in ttext
        twpl = os.path.join(tout, "mission.waypoints")
        if tcode == 0 and os.path.exists(twpl):
            _, titems = read_wpl(twpl)
            with open(os.path.join(tout, "plan.json")) as f:
                records = json.load(f)["waypoints"]
            err = 0.0
            wps = [r for r in records if r["command"] == 16]
            twps = [t for t in titems if t[1] == 16]
            if len(wps) != len(twps):
                err = float("inf")
            for (f1, c1, tla, tlo, tal), rec in zip(twps, wps):
                if f1 == 10:
                    err = max(err, abs(tal - (rec["alt_amsl"] - dem.height(tla, tlo))))
        elif t_refused:
            trefused += 1
        status = ""
        if breaks and not failed:
            status = "  BREAKS THE BAND SILENTLY at item %d (%.1f..%.1f m)" % (
                breaks[0][0], breaks[0][1], breaks[0][2])
            bad += 1
        elif breaks:
            status = "  breaks the band, check FAILS (exit %d)" % code
            bad += code != 1
        if t_refused:
            status += "  terrain frame refused (exit 1): %s" % ttext.strip().splitlines()[-1][:160]
        elif not (err <= 1.0):
            status += "  terrain frame off by %.2f m (plan exit %d)" % (err, tcode)
            bad += 1
        print("%5d %5.1f  %4d %5.2f %5.0f  %4d  %7.2f  %7.2f  %6.2f%s" % (
            k, d / 1000, code, secs, mib, len(walked), lo, hi, err, status))
    print("%d routes, %d refused, %d refused in the terrain frame, %d not as required"
          % (args.routes, refused, trefused, bad))
    sys.exit(1 if bad else 0)


if __name__ == "__main__":
    main()
