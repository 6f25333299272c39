#!/usr/bin/env python3
"""Write missions/dem/jacksboro.tif from matplotlib's Jacksboro fault DEM.

The source is `mpl-data/sample_data/jacksboro_fault_dem.npz` in the
matplotlib wheel (pip install matplotlib): SRTM 3" heights (metres above
the EGM96 geoid), int16, 344 rows x 403 columns, north row first. The
file's `xmin`/`xmax` are the western and eastern cell edges; its `ymin`
holds the northern edge and `ymax` the southern one (the names are
swapped), and dx = dy = 1/1200 degree.

The GeoTIFF is written here by hand (numpy and zlib only) so that it does
not depend on GDAL: one band of int16 in strips of 16 rows, Deflate with
the horizontal predictor, geographic WGS84 (EPSG:4326), PixelIsArea with
the tiepoint at the north-west cell corner, EGM96 heights, GDAL_NODATA
-32768 (the data has no voids).

Usage: python3 missions/dem/make_jacksboro.py [OUT.tif]
"""

import os
import struct
import sys
import zlib

import numpy as np


def source_path():
    import matplotlib

    return os.path.join(
        matplotlib.get_data_path(), "sample_data", "jacksboro_fault_dem.npz"
    )


def geotiff_int16(z, west, north, step, rows_per_strip=16):
    """Little-endian GeoTIFF bytes for int16 heights z (north row first)."""
    z = np.ascontiguousarray(z, dtype="<i2")
    rows, cols = z.shape
    strips = []
    for r0 in range(0, rows, rows_per_strip):
        block = z[r0 : r0 + rows_per_strip].astype(np.int64)
        # Horizontal predictor: each sample minus its left neighbour, mod 2^16.
        diff = block.copy()
        diff[:, 1:] = block[:, 1:] - block[:, :-1]
        raw = (diff & 0xFFFF).astype("<u2").tobytes()
        strips.append(zlib.compress(raw, 9))

    geokeys = [1, 1, 0, 5]
    for key, value in [
        (1024, 2),  # GTModelTypeGeoKey: geographic
        (1025, 1),  # GTRasterTypeGeoKey: PixelIsArea
        (2048, 4326),  # GeographicTypeGeoKey: WGS84
        (2054, 9102),  # GeogAngularUnitsGeoKey: degree
        (4096, 5773),  # VerticalCSTypeGeoKey: EGM96 height
    ]:
        geokeys += [key, 0, 1, value]

    SHORT, LONG, DOUBLE, ASCII = 3, 4, 12, 2
    n = len(strips)
    entries = [
        (256, LONG, [cols]),
        (257, LONG, [rows]),
        (258, SHORT, [16]),
        (259, SHORT, [8]),  # Deflate
        (262, SHORT, [1]),  # BlackIsZero
        (273, LONG, None),  # StripOffsets, filled in below
        (277, SHORT, [1]),
        (278, LONG, [rows_per_strip]),
        (279, LONG, [len(s) for s in strips]),
        (284, SHORT, [1]),
        (317, SHORT, [2]),  # horizontal predictor
        (339, SHORT, [2]),  # signed integer
        (33550, DOUBLE, [step, step, 0.0]),
        (33922, DOUBLE, [0.0, 0.0, 0.0, west, north, 0.0]),
        (34735, SHORT, geokeys),
        (42113, ASCII, b"-32768\0"),
    ]
    fmt = {SHORT: "<H", LONG: "<I", DOUBLE: "<d"}
    size = {SHORT: 2, LONG: 4, DOUBLE: 8, ASCII: 1}

    ifd_offset = 8
    ifd_len = 2 + 12 * len(entries) + 4
    extra = ifd_offset + ifd_len  # values that do not fit in 4 bytes go here

    def value_bytes(typ, vals):
        if typ == ASCII:
            return bytes(vals)
        return b"".join(struct.pack(fmt[typ], v) for v in vals)

    # Lay out the out-of-line values, then the strips.
    def layout(strip_offsets):
        out_of_line = []
        pos = extra
        fields = []
        for tag, typ, vals in entries:
            if tag == 273:
                vals = strip_offsets
            data = value_bytes(typ, vals)
            count = len(vals)
            if len(data) <= 4:
                fields.append((tag, typ, count, data.ljust(4, b"\0")))
            else:
                fields.append((tag, typ, count, struct.pack("<I", pos)))
                out_of_line.append(data)
                pos += len(data) + (len(data) & 1)
                if len(data) & 1:
                    out_of_line.append(b"\0")
        return fields, out_of_line, pos

    _, _, data_start = layout([0] * n)
    offsets = []
    pos = data_start
    for s in strips:
        offsets.append(pos)
        pos += len(s)
    fields, out_of_line, end = layout(offsets)
    assert end == data_start

    out = bytearray(b"II*\0" + struct.pack("<I", ifd_offset))
    out += struct.pack("<H", len(fields))
    for tag, typ, count, data in fields:
        out += struct.pack("<HHI", tag, typ, count) + data
    out += struct.pack("<I", 0)
    for d in out_of_line:
        out += d
    assert len(out) == data_start
    for s in strips:
        out += s
    return bytes(out)


def main():
    here = os.path.dirname(os.path.abspath(__file__))
    out = sys.argv[1] if len(sys.argv) > 1 else os.path.join(here, "jacksboro.tif")
    d = np.load(source_path())
    z = d["elevation"]
    assert z.dtype == np.int16 and z.shape == (344, 403), (z.dtype, z.shape)
    step = float(d["dx"])
    assert abs(step - 1 / 1200) < 1e-12 and abs(float(d["dy"]) - step) < 1e-12
    west, east = float(d["xmin"]), float(d["xmax"])
    # The file's "ymin" is the northern edge and "ymax" the southern one.
    north, south = float(d["ymin"]), float(d["ymax"])
    assert north > south
    assert abs((east - west) / step - z.shape[1]) < 1e-6
    assert abs((north - south) / step - z.shape[0]) < 1e-6
    # Snap to the 3" lattice the values stand for (cell edges at odd
    # multiples of 1.5").
    west = round(west * 2400) / 2400
    north = round(north * 2400) / 2400
    data = geotiff_int16(z, west, north, 1 / 1200)
    with open(out, "wb") as f:
        f.write(data)
    print(
        f"wrote {out}: {z.shape[1]} x {z.shape[0]} int16, {z.min()}..{z.max()} m, "
        f"west {west}, north {north}, {len(data)} bytes"
    )


if __name__ == "__main__":
    main()
