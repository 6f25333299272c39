#!/usr/bin/env python3
"""Write SYNTHETIC SRTM 3" tiles (.hgt, 1201 x 1201 big-endian int16, north
row first) of seeded fractal relief, for benchmarks and tests of tile
folders and long routes. They are not real ground.

    python3 missions/dem/make_tiles_3s.py DIR [--seed S] [--tiles N36W085,N36W084]

Relief: fractal value noise (seven octaves, each half the amplitude of the
one before, from 50 km hills down to 700 m) plus ridges, 150..1150 m. The
noise lattice is fixed to whole 3" samples of the earth, not to a tile, so
neighbouring tiles agree on their shared edge samples, as real SRTM tiles
do. Standard library only; about 10 s a tile. Same seed, same bytes.
"""

import argparse
import os
import struct
import sys

N = 1201
MASK = (1 << 64) - 1


def mix(x):
    """splitmix64's finaliser: a well-spread 64-bit hash."""
    x = (x + 0x9E3779B97F4A7C15) & MASK
    x = ((x ^ (x >> 30)) * 0xBF58476D1CE4E5B9) & MASK
    x = ((x ^ (x >> 27)) * 0x94D049BB133111EB) & MASK
    return x ^ (x >> 31)


def lattice_value(seed, octave, i, j):
    """Value in [0, 1) of lattice node (i, j) of an octave."""
    h = mix(seed * 1_000_003 + octave)
    h = mix(h ^ (i & MASK))
    h = mix(h ^ (j & MASK))
    return (h >> 11) / float(1 << 53)


def smooth(t):
    return t * t * (3.0 - 2.0 * t)


def tile(seed, lat, lon):
    """Heights (list of rows, north first) of the tile with SW corner (lat, lon)."""
    # Global sample indices: column from 180 W, row from 90 N.
    col0 = (lon + 180) * (N - 1)
    row0 = (90 - (lat + 1)) * (N - 1)
    octaves = [(600, 420.0), (300, 230.0), (150, 120.0), (75, 60.0), (37, 30.0), (18, 15.0), (9, 7.0)]
    rows = [[0.0] * N for _ in range(N)]
    for o, (cell, amp) in enumerate(octaves):
        k0 = col0 // cell
        k1 = (col0 + N - 1) // cell + 1
        cols = list(range(k0, k1 + 1))
        # Per column: the lattice cell and the smoothed offset in it.
        ci = [(col0 + c) // cell - k0 for c in range(N)]
        cf = [smooth(((col0 + c) % cell) / cell) for c in range(N)]
        cache = {}

        def lat_row(j):
            if j not in cache:
                cache[j] = [lattice_value(seed, o, k, j) for k in cols]
            return cache[j]

        ridged = o < 3
        for r in range(N):
            g = row0 + r
            j = g // cell
            f = smooth((g % cell) / cell)
            a, b = lat_row(j), lat_row(j + 1)
            v = [x + (y - x) * f for x, y in zip(a, b)]
            out = rows[r]
            for c in range(N):
                k = ci[c]
                n = v[k] + (v[k + 1] - v[k]) * cf[c]
                if ridged:
                    n = 1.0 - abs(2.0 * n - 1.0)
                out[c] += amp * n
            if len(cache) > 4:
                for key in [key for key in cache if key < j]:
                    del cache[key]
    return [[int(round(150.0 + h)) for h in row] for row in rows]


def parse_tile(name):
    s = name.upper().removesuffix(".HGT")
    if len(s) != 7 or s[0] not in "NS" or s[3] not in "EW":
        raise ValueError(f"not a tile name like N36W085: {name}")
    lat = int(s[1:3]) * (1 if s[0] == "N" else -1)
    lon = int(s[4:7]) * (1 if s[3] == "E" else -1)
    return s, lat, lon


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("dir")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--tiles", default="N36W085,N36W084")
    args = ap.parse_args()
    os.makedirs(args.dir, exist_ok=True)
    for name in args.tiles.split(","):
        s, lat, lon = parse_tile(name)
        path = os.path.join(args.dir, s + ".hgt")
        z = tile(args.seed, lat, lon)
        with open(path, "wb") as f:
            for row in z:
                f.write(struct.pack(">%dh" % N, *row))
        lo = min(min(r) for r in z)
        hi = max(max(r) for r in z)
        print(f"{path}: synthetic 3\" tile, seed {args.seed}, {lo}..{hi} m", file=sys.stderr)


if __name__ == "__main__":
    main()
