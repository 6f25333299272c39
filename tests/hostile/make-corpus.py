#!/usr/bin/env python3
"""Write a corpus of hostile input files and the commands that read them.

    tests/hostile/make-corpus.py OUT_DIR

OUT_DIR gets the files (FIFOs, a decompression bomb, broken GeoTIFFs and
.hgt tiles, bad obstacle files, signing states from the future, mission
files that break firmware limits, ...) and `cases.json`: a list of
{"name", "args", "expect"} where `args` is a dhole command line run in
OUT_DIR and `expect` the exit codes that are a correct refusal. Nothing
here is committed as a binary: tests/hostile_corpus.rs runs this script
into a temporary directory and then every case under a timeout, counting
panics, hangs and false successes (all must be 0).

Only the Python standard library is used. REPO is the repository root
(for the example missions and DEM); the script finds it from its own
path.
"""

import json
import math
import os
import struct
import sys
import zlib

REPO = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", ".."))
CASES = []


def case(name, args, expect):
    CASES.append({"name": name, "args": args, "expect": expect})


def write(out, name, data):
    mode = "wb" if isinstance(data, bytes) else "w"
    with open(os.path.join(out, name), mode) as f:
        f.write(data)


# --- GeoTIFF ----------------------------------------------------------

SHORT, LONG, DOUBLE = 3, 4, 12
WGS84_KEYS = [1, 1, 0, 4, 1024, 0, 1, 2, 1025, 0, 1, 1, 2048, 0, 1, 4326, 2054, 0, 1, 9102]


def tiff(cols, rows, strips, bits=16, fmt=2, compression=1, keys=WGS84_KEYS,
         scale=(1 / 3600, 1 / 3600, 0.0), tie=(0, 0, 0, -85.0, 42.0, 0),
         matrix=None, offsets=None, counts=None):
    """A little-endian classic TIFF with one IFD: `strips` are the (already
    compressed) strip bytes, all rows in one strip per entry."""
    tags = []  # (id, type, values)
    tags.append((256, LONG, [cols]))
    tags.append((257, LONG, [rows]))
    tags.append((258, SHORT, [bits]))
    tags.append((259, SHORT, [compression]))
    tags.append((262, SHORT, [1]))
    tags.append((273, LONG, None))  # strip offsets, filled below
    tags.append((277, SHORT, [1]))
    tags.append((278, LONG, [max(1, math.ceil(rows / max(1, len(strips))))]))
    tags.append((279, LONG, counts if counts is not None else [len(s) for s in strips]))
    tags.append((284, SHORT, [1]))
    tags.append((339, SHORT, [fmt]))
    if matrix is not None:
        tags.append((34264, DOUBLE, list(matrix)))
    else:
        tags.append((33550, DOUBLE, list(scale)))
        tags.append((33922, DOUBLE, list(tie)))
    if keys is not None:
        tags.append((34735, SHORT, list(keys)))
    tags.sort(key=lambda t: t[0])
    size = {SHORT: 2, LONG: 4, DOUBLE: 8}
    n = len(tags)
    ifd_end = 8 + 2 + 12 * n + 4
    # Values that do not fit in 4 bytes go after the IFD, in tag order.
    extra = b""
    placed = {}
    nstrips = len(strips) if offsets is None else len(offsets)
    for tid, ty, vals in tags:
        count = nstrips if tid == 273 else len(vals)
        if size[ty] * count > 4:
            placed[tid] = ifd_end + len(extra)
            extra += b"\0" * (size[ty] * count)
    data_at = ifd_end + len(extra)
    if offsets is None:
        offsets, at = [], data_at
        for s in strips:
            offsets.append(at)
            at += len(s)
    extra = bytearray(extra)
    ifd = struct.pack("<2sH I", b"II", 42, 8) + struct.pack("<H", n)
    for tid, ty, vals in tags:
        if tid == 273:
            vals = offsets
        fmtc = {SHORT: "H", LONG: "I", DOUBLE: "d"}[ty]
        packed = struct.pack("<%d%s" % (len(vals), fmtc), *vals)
        if tid in placed:
            o = placed[tid] - ifd_end
            extra[o:o + len(packed)] = packed
            ifd += struct.pack("<HHII", tid, ty, len(vals), placed[tid])
        else:
            ifd += struct.pack("<HHI", tid, ty, len(vals)) + packed.ljust(4, b"\0")
    ifd += struct.pack("<I", 0)
    return ifd + bytes(extra) + b"".join(strips)


def flat_i16(cols, rows, z=100):
    return struct.pack("<%dh" % (cols * rows), *([z] * (cols * rows)))


def bomb(cols, rows, bytes_per_sample):
    c = zlib.compressobj(1)
    chunk = b"\0" * (1 << 20)
    left = cols * rows * bytes_per_sample
    parts = []
    while left > 0:
        k = min(left, len(chunk))
        parts.append(c.compress(chunk[:k]))
        left -= k
    parts.append(c.flush())
    return b"".join(parts)


def dems(out):
    good = tiff(64, 64, [flat_i16(64, 64)])
    write(out, "good.tif", good)
    case("a good GeoTIFF reads", ["dem", "good.tif"], [0])
    os.mkfifo(os.path.join(out, "fifo.tif"))
    case("FIFO as a GeoTIFF", ["dem", "fifo.tif"], [2])
    os.mkfifo(os.path.join(out, "N41W085.hgt"))
    case("FIFO as an .hgt tile", ["dem", "N41W085.hgt"], [2])
    os.symlink("/dev/zero", os.path.join(out, "N40W085.hgt"))
    case("a device as an .hgt tile", ["dem", "N40W085.hgt"], [2])
    os.mkdir(os.path.join(out, "dir.tif"))
    case("a directory as a GeoTIFF", ["dem", "dir.tif"], [2])
    write(out, "bomb.tif", tiff(10000, 10000, [bomb(10000, 10000, 8)], bits=64, fmt=3,
                                compression=8))
    case("Deflate bomb, 10000 x 10000 float64", ["dem", "bomb.tif"], [2])
    write(out, "bomb32.tif", tiff(9000, 9000, [bomb(9000, 9000, 4)], bits=32, fmt=3,
                                  compression=8))
    case("Deflate bomb, 9000 x 9000 float32", ["dem", "bomb32.tif"], [2])
    write(out, "truncated.tif", good[: len(good) // 2])
    case("truncated GeoTIFF", ["dem", "truncated.tif"], [2])
    write(out, "header8.tif", good[:7])
    case("shorter than a TIFF header", ["dem", "header8.tif"], [2])
    write(out, "huge-header.tif", tiff(200000, 200000, [b"\0" * 16]))
    case("200000 x 200000 header", ["dem", "huge-header.tif"], [2])
    write(out, "strip-past-end.tif", tiff(64, 64, [flat_i16(64, 64)], offsets=[10 ** 9],
                                         counts=[64 * 64 * 2]))
    case("a strip past the end of the file", ["dem", "strip-past-end.tif"], [2])
    write(out, "lzw-garbage.tif", tiff(64, 64, [os.urandom(3000)], compression=5))
    case("LZW garbage", ["dem", "lzw-garbage.tif"], [2])
    write(out, "deflate-garbage.tif", tiff(64, 64, [os.urandom(3000)], compression=8))
    case("Deflate garbage", ["dem", "deflate-garbage.tif"], [2])
    projected = [1, 1, 0, 3, 1024, 0, 1, 1, 1025, 0, 1, 1, 3072, 0, 1, 32616]
    write(out, "projected.tif", tiff(64, 64, [flat_i16(64, 64)], keys=projected))
    case("a projected CRS", ["dem", "projected.tif"], [2])
    rotated = [0.0002, 0.0001, 0, -85.0, 0.0001, -0.0002, 0, 42.0, 0, 0, 0, 0, 0, 0, 0, 1]
    write(out, "rotated.tif", tiff(64, 64, [flat_i16(64, 64)], matrix=rotated))
    case("a rotated transform", ["dem", "rotated.tif"], [2])
    write(out, "no-geokeys.tif", tiff(64, 64, [flat_i16(64, 64)], keys=None))
    case("no geokeys", ["dem", "no-geokeys.tif"], [2])
    write(out, "N41W086.hgt", b"\0" * 1000)
    case(".hgt of the wrong size", ["dem", "N41W086.hgt"], [2])
    write(out, "tile.hgt", b"\0" * (2 * 1201 * 1201))
    case(".hgt with no corner in its name", ["dem", "tile.hgt"], [2])
    write(out, "empty.tif", b"")
    case("empty GeoTIFF", ["dem", "empty.tif"], [2])


# --- obstacle files (need a DEM mission) --------------------------------

def obstacles(out):
    with open(os.path.join(REPO, "missions", "jacksboro.toml")) as f:
        toml = f.read()
    toml = toml.replace('dem = "dem/jacksboro.tif"',
                        'dem = %s' % json.dumps(os.path.join(REPO, "missions", "dem", "jacksboro.tif")))

    def mission(name, obstacle_file):
        write(out, name, toml.replace('obstacles = "jacksboro-obstacles.geojson"',
                                      'obstacles = %s' % json.dumps(obstacle_file)))

    def poly(coords, props=None):
        return {"type": "Feature", "properties": props or {"name": "z", "nofly": True},
                "geometry": {"type": "Polygon", "coordinates": [coords]}}

    def fc(features):
        return json.dumps({"type": "FeatureCollection", "features": features})

    files = {
        "self-crossing.geojson": fc([poly([[-84.19, 36.527], [-84.185, 36.531], [-84.185, 36.527],
                                           [-84.19, 36.531], [-84.19, 36.527]])]),
        "nan.geojson": fc([poly([[-84.19, 36.527], [-84.185, 36.527], [-84.185, 36.531],
                                 [-84.19, 36.531], [-84.19, 36.527]])]).replace("36.531", "NaN", 1),
        "deep.geojson": "[" * 100000 + "]" * 100000,
        "not-json.geojson": "\x00\x01\x02 not json",
    }
    for name, text in files.items():
        write(out, name, text)
    with open(os.path.join(out, "big.geojson"), "w") as f:
        f.write('{"type": "FeatureCollection", "features": []}')
        f.write(" " * (17 * 1024 * 1024))
    files["big.geojson"] = None
    os.mkfifo(os.path.join(out, "fifo.geojson"))
    files["fifo.geojson"] = None
    for i, name in enumerate(sorted(files)):
        m = "obstacles-%d.toml" % i
        mission(m, name)
        case("obstacle file " + name, ["check", "x.waypoints", "--mission", m], [2])


# --- mission files, fences and rally points ---------------------------

def missions(out):
    os.mkfifo(os.path.join(out, "fifo.plan"))
    paper = os.path.join(REPO, "missions", "paper.toml")
    case("FIFO as a .plan", ["check", "fifo.plan", "--mission", paper], [2])
    os.mkfifo(os.path.join(out, "fifo.toml"))
    case("FIFO as a mission file", ["plan", "fifo.toml", "--quiet", "--no-render", "--out", "o"], [2])
    os.mkfifo(os.path.join(out, "fifo-plan.json"))
    case("FIFO as a plan.json", ["export", "fifo-plan.json", "-o", "e.plan"], [2])
    case("FIFO as a plan.json to render", ["render", "fifo-plan.json", "-o", "r.png"], [2])
    write(out, "x.waypoints", "QGC WPL 110\n0\t1\t0\t16\t0\t0\t0\t0\t-35.36\t149.16\t584\t1\n")
    with open(os.path.join(out, "big.plan"), "w") as f:
        f.write("{")
        f.write(" " * (33 * 1024 * 1024))
        f.write("}")
    case(".plan over 32 MiB", ["check", "big.plan", "--mission", paper], [2])
    write(out, "nan.waypoints",
          "QGC WPL 110\n0\t1\t0\t16\t0\t0\t0\t0\tnan\t149.16\t584\t1\n")
    case("NaN latitude in .waypoints", ["check", "nan.waypoints", "--mission", paper], [2])

    with open(os.path.join(REPO, "missions", "paper-nofly.toml")) as f:
        nofly = f.read() + "\n[planner]\nbudget = 3000\n"
    ring = ", ".join("[%.4f, %.4f]" % (80 + 6 * math.cos(a), 20 + 6 * math.sin(a))
                     for a in (k / 300 * 2 * math.pi for k in range(300)))
    write(out, "ring.toml", nofly + '\n[[fence.no_fly]]\nname = "ring"\npolygon = [%s]\n' % ring)
    case("300-vertex no-fly polygon (ArduPilot takes 255)",
         ["plan", "ring.toml", "--quiet", "--no-render", "--out", "ring"], [2])
    crossing = "[[20, 80], [30, 90], [30, 80], [20, 90]]"
    write(out, "crossing.toml", nofly + '\n[[fence.no_fly]]\nname = "bow"\npolygon = %s\n' % crossing)
    case("self-crossing no-fly polygon",
         ["plan", "crossing.toml", "--quiet", "--no-render", "--out", "crossing"], [2])
    write(out, "rally-out.toml", nofly + '\n[[rally]]\nname = "far"\nat = [500.0, 500.0, 80.0]\n')
    case("rally point outside the map",
         ["plan", "rally-out.toml", "--quiet", "--no-render", "--out", "rally-out"], [2])
    write(out, "rally-nan.toml", nofly + '\n[[rally]]\nname = "nan"\nat = [nan, 50.0, 80.0]\n')
    case("NaN rally point",
         ["plan", "rally-nan.toml", "--quiet", "--no-render", "--out", "rally-nan"], [2])
    # A small .plan over the no-fly example's ground, checked against its
    # mission file: the fence is the map and the no-fly circle.
    def item(cmd, lat, lon, alt, seq):
        return {"AMSLAltAboveTerrain": None, "Altitude": alt, "AltitudeMode": 1,
                "autoContinue": True, "command": cmd, "doJumpId": seq, "frame": 3,
                "params": [0.0, 0.0, 0.0, None, lat, lon, alt], "type": "SimpleItem"}

    def plan(rally):
        return json.dumps({
            "fileType": "Plan", "groundStation": "corpus", "version": 1,
            "geoFence": {"version": 2, "circles": [], "polygons": [{
                "inclusion": True, "version": 1, "polygon": [
                    [-35.363352125, 149.165126978], [-35.363352121, 149.166227196],
                    [-35.362450874, 149.166227185], [-35.362450878, 149.165126979]]}]},
            "mission": {"cruiseSpeed": 2.0, "hoverSpeed": 2.0, "firmwareType": 3,
                        "vehicleType": 2, "version": 2,
                        "plannedHomePosition": [-35.363262, 149.165237, 584.0],
                        "items": [item(22, -35.363262, 149.165237, 60.0, 1),
                                  item(16, -35.36305, 149.16560, 60.0, 2),
                                  item(21, -35.362541, 149.166117, 0.0, 3)]},
            "rallyPoints": {"version": 2, "points": rally},
        })

    nofly_toml = os.path.join(REPO, "missions", "paper-nofly.toml")
    write(out, "rally-outside.plan", plan([[-35.353081753, 149.16529201, 69.9]]))
    case("check a .plan whose rally point is outside the fence",
         ["check", "rally-outside.plan", "--mission", nofly_toml], [1])
    write(out, "rally-high.plan", plan([[-35.363081753, 149.16529201, 40000.0]]))
    case("check a .plan with a rally point at 40000 m",
         ["check", "rally-high.plan", "--mission", nofly_toml], [2])
    rally40 = "".join('\n[[rally]]\nname = "r%d"\nat = [%.1f, 85.0, 80.0]\n' % (k, 5 + 2 * k)
                      for k in range(40))
    write(out, "rally40.toml", nofly + rally40)
    case("40 rally points plan for ArduPilot",
         ["plan", "rally40.toml", "--quiet", "--no-render", "--out", "rally40"], [0])
    case("40 rally points exported for PX4 (32)",
         ["export", "rally40/plan.json", "--firmware", "px4", "-o", "px4.plan"], [2])


# --- signing keys and state -------------------------------------------

def signing(out):
    write(out, "good.key", "00" * 32 + "\n")
    os.mkfifo(os.path.join(out, "fifo.key"))
    write(out, "big.key", "0" * 2000)
    os.mkfifo(os.path.join(out, "fifo.signing"))
    # 10 us units since 2015-01-01.
    import time
    now = int((time.time() - 1420070400) * 100000)
    states = {
        "future-stream.signing": "own %d\nstream 0 255 190 %d\n" % (now, now + 3600 * 100000),
        "own-2-48.signing": "own %d\n" % (1 << 48),
        "own-max.signing": "own %d\n" % (2 ** 64 - 1),
        "own-future.signing": "own %d\n" % (now + 86400 * 100000),
        "garbage.signing": "stream x y z\n",
    }
    for name, body in states.items():
        write(out, name, "# dhole signing state 1\n" + body)
    mock = ["mock-autopilot", "--listen", "udpin:127.0.0.1:0", "--signing-key"]
    case("FIFO as a signing key", mock + ["fifo.key"], [2])
    case("signing key over 1024 bytes", mock + ["big.key"], [2])
    case("FIFO as the signing state", mock + ["good.key", "--signing-state", "fifo.signing"], [2])
    for name in sorted(states):
        case("signing state " + name, mock + ["good.key", "--signing-state", name], [2])


# --- the link ---------------------------------------------------------

def link(out):
    write(out, "afile", "x")
    case("download into a path under a regular file",
         ["download", "-o", "afile/x.plan", "--connect", "udpout:127.0.0.1:9", "--wait-ms", "3000"],
         [2])
    os.mkdir(os.path.join(out, "adir.plan"))
    case("download onto a directory",
         ["download", "-o", "adir.plan", "--connect", "udpout:127.0.0.1:9", "--wait-ms", "3000"],
         [2])


def main():
    if len(sys.argv) != 2:
        sys.exit(__doc__)
    out = sys.argv[1]
    os.makedirs(out, exist_ok=True)
    dems(out)
    missions(out)
    obstacles(out)
    signing(out)
    link(out)
    with open(os.path.join(out, "cases.json"), "w") as f:
        json.dump(CASES, f, indent=1)
    print("%d cases in %s" % (len(CASES), os.path.join(out, "cases.json")))


if __name__ == "__main__":
    main()
