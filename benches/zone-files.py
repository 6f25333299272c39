#!/usr/bin/env python3
"""Write the zone missions of docs/performance.md's "Zones" figures into DIR.

    benches/zone-files.py DIR

DIR/many.toml: missions/jacksboro.toml with a fence and an obstacle file
of 10 000 extra features (DIR/many.geojson): 9 900 squares over the
country around, outside the map and the DEM, 90 masts in the map's
north-east corner, 10 no-fly squares across its south edge (the same
file tests/zone_data.rs generates). DIR/many-40k.toml: the same with
39 900 features outside (load time against size).
DIR/jagged.toml: missions/paper.toml with one no-fly polygon of 20 000
vertices, a wavy ring of radius 9 to 11 m around (50, 50) (a mission
file holds at most 1 MiB, which 100 000 vertices do not fit).
DIR/jagged-20k.toml, DIR/jagged-100k.toml: missions/jacksboro.toml with
an obstacle file (DIR/jagged-N.geojson) of its own features plus one
no-fly polygon of N vertices across the straight line, a wavy ring of
radius 360 to 440 m around the middle of the route, without a [fence]
table (no autopilot takes a fence polygon that large).
DIR/cup.toml: a cup-shaped no-fly polygon around the start, open away
from the goal, over flat ground.
"""
import json
import math
import os
import sys

root = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "missions")
out = sys.argv[1]
os.makedirs(out, exist_ok=True)
dem = os.path.join(out, "dem")
if not os.path.exists(dem):
    os.symlink(os.path.join(root, "dem"), dem)


def square(lat, lon, side):
    return [[[lon, lat], [lon + side, lat], [lon + side, lat + side], [lon, lat + side], [lon, lat]]]


for far, tag in [(9900, "many"), (39900, "many-40k")]:
    with open(os.path.join(root, "jacksboro-obstacles.geojson")) as f:
        doc = json.load(f)
    features = doc["features"]
    own = len(features)
    for k in range(far):
        lat, lon = 37.0 + (k // 100) * 0.01, -85.0 + (k % 100) * 0.01
        props = ({"name": f"far zone {k}", "nofly": True} if k % 3 == 0
                 else {"name": f"far building {k}", "height_m": 20, "ref": "agl"})
        features.append({"type": "Feature", "properties": props,
                         "geometry": {"type": "Polygon", "coordinates": square(lat, lon, 0.002)}})
    for k in range(90):
        lat, lon = 36.5505 + (k // 10) * 0.0006, -84.1795 + (k % 10) * 0.0009
        features.append({"type": "Feature",
                         "properties": {"name": f"mast {k}", "height_m": 15, "ref": "agl", "radius_m": 5},
                         "geometry": {"type": "Point", "coordinates": [lon, lat]}})
    k = 0
    while len(features) < own + far + 100:
        features.append({"type": "Feature", "properties": {"name": f"edge zone {k}", "nofly": True},
                         "geometry": {"type": "Polygon",
                                      "coordinates": square(36.5180, -84.2300 + k * 0.004, 0.003)}})
        k += 1
    with open(os.path.join(out, f"{tag}.geojson"), "w") as f:
        json.dump(doc, f)
    with open(os.path.join(root, "jacksboro.toml")) as f:
        text = f.read().replace("jacksboro-obstacles.geojson", f"{tag}.geojson")
    with open(os.path.join(out, f"{tag}.toml"), "w") as f:
        f.write(text + "\n[fence]\n")

n = 20000
ring = []
for k in range(n):
    a = k / n * 2 * math.pi
    r = 10.0 + math.sin(50 * a)
    ring.append(f"[{50 + r * math.cos(a):.6f}, {50 + r * math.sin(a):.6f}]")
with open(os.path.join(root, "paper.toml")) as f:
    paper = f.read()
with open(os.path.join(out, "jagged.toml"), "w") as f:
    f.write(paper + '\n[fence]\n\n[[fence.no_fly]]\nname = "jagged"\npolygon = [' + ", ".join(ring) + "]\n")

for n, tag in [(20000, "20k"), (100000, "100k")]:
    with open(os.path.join(root, "jacksboro-obstacles.geojson")) as f:
        doc = json.load(f)
    lat0, lon0 = 36.53875, -84.2175
    per_lon = 111320.0 * math.cos(math.radians(lat0))
    ring = []
    for k in range(n):
        a = k / n * 2 * math.pi
        r = 400.0 + 40.0 * math.sin(50 * a)
        ring.append([round(lon0 + r * math.cos(a) / per_lon, 7),
                     round(lat0 + r * math.sin(a) / 111320.0, 7)])
    ring.append(ring[0])
    doc["features"].append({"type": "Feature", "properties": {"name": f"jagged {tag}", "nofly": True},
                            "geometry": {"type": "Polygon", "coordinates": [ring]}})
    with open(os.path.join(out, f"jagged-{tag}.geojson"), "w") as f:
        json.dump(doc, f)
    with open(os.path.join(root, "jacksboro.toml")) as f:
        text = f.read().replace("jacksboro-obstacles.geojson", f"jagged-{tag}.geojson")
    with open(os.path.join(out, f"jagged-{tag}.toml"), "w") as f:
        # No [fence]: no autopilot takes a fence polygon of so many vertices
        # (ArduPilot 255, PX4 64 fence items), so the zone stays an obstacle
        # the plan goes round and the check judges exactly.
        f.write(text)

with open(os.path.join(out, "cup.toml"), "w") as f:
    f.write('''name = "cup"
start = [50.0, 30.0, 10.0]
goal = [50.0, 90.0, 10.0]

[terrain]
peaks_min = 0
peaks_max = 0
hills = 0

[home]
lat = -35.363262
lon = 149.165237
alt_amsl = 584.0

[fence]
margin = 2.0

[[fence.no_fly]]
name = "cup"
polygon = [[15, 45], [85, 45], [85, 15], [78, 15], [78, 40], [22, 40], [22, 15], [15, 15]]
''')
