#!/usr/bin/env python3
"""Write a synthetic full 1" SRTM tile in both formats, for timing loads.

N36W085.hgt: 3601 x 3601 big-endian int16 (25.9 MB), and N36W085.tif:
the same samples as a GeoTIFF in Deflate strips with the horizontal
predictor (written with make_jacksboro.geotiff_int16). The surface is a
few Gaussian ridges over a tilted plane with a small void patch, so the
heights vary like real ground and compress like it.

Usage: python3 missions/dem/make_tile_1s.py OUT_DIR
"""

import os
import sys

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from make_jacksboro import geotiff_int16  # noqa: E402


def main():
    out = sys.argv[1] if len(sys.argv) > 1 else "."
    n = 3601
    r, c = np.mgrid[0:n, 0:n].astype(np.float64) / (n - 1)
    z = 300 + 200 * c + 100 * r
    for (cr, cc, h, s) in [(0.3, 0.4, 600, 0.05), (0.7, 0.2, 400, 0.08), (0.5, 0.8, 700, 0.03)]:
        z += h * np.exp(-(((r - cr) / s) ** 2) - ((c - cc) / s) ** 2)
    z += 5 * np.sin(c * 400) * np.cos(r * 300)
    z = np.round(z).astype(np.int16)
    z[1000:1010, 2000:2010] = -32768
    z.astype(">i2").tofile(os.path.join(out, "N36W085.hgt"))
    # A 1" tile's samples lie on the whole-degree lines: as PixelIsArea
    # the pixel corners are half a second outside them.
    step = 1 / 3600
    data = geotiff_int16(z, -85 - step / 2, 37 + step / 2, step, rows_per_strip=16)
    with open(os.path.join(out, "N36W085.tif"), "wb") as f:
        f.write(data)
    print(f"wrote {out}/N36W085.hgt and {out}/N36W085.tif ({len(data)} bytes)")


if __name__ == "__main__":
    main()
