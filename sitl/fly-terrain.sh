#!/usr/bin/env bash
# Fly missions/jacksboro.toml in the terrain frame in ArduCopter SITL, on
# DEM heights served by dhole, and judge what the vehicle commanded.
#
#   DHOLE_SITL=/path/to/arducopter sitl/fly-terrain.sh
#
# The mission file is planned with `[vehicle] alt_ref = "terrain"` (a copy
# in OUT, default out/sitl-terrain), flown by sitl/fly.py --serve-terrain
# (upload --verify --serve-terrain, then dhole terrain-server on the same
# link for the flight), judged by sitl/terrain_targets.py (the vehicle's
# targets against dhole's model of them: each waypoint's height above
# terrain on the vehicle's own grid, `dhole export --format
# terrain-targets`) and by `dhole track --flat-ground-sim`. About 25 minutes of
# simulated flight. SPEEDUP (default 40) can be set; FLY_ARGS passes
# options to fly.py. TERRAIN_SPACING (default 100) is the vehicle's grid:
# the mission is planned with `[vehicle] terrain_spacing` at it and the
# vehicle flies with the parameter set to it. Exit 0 when both judges pass.
set -uo pipefail
ROOT="$(cd "$(dirname "$0")/.." && pwd)"
DHOLE="${DHOLE:-$ROOT/target/debug/dhole}"
OUT="${OUT:-$ROOT/out/sitl-terrain}"
SPEEDUP="${SPEEDUP:-40}"
SPACING="${TERRAIN_SPACING:-100}"
[ -x "$DHOLE" ] || { echo "fly-terrain: $DHOLE not found; run 'cargo build' or set DHOLE" >&2; exit 2; }
mkdir -p "$OUT"
m="$ROOT/missions"
sed -e "s|dem = \"dem/jacksboro.tif\"|dem = \"$m/dem/jacksboro.tif\"|" \
    -e "s|obstacles = \"jacksboro-obstacles.geojson\"|obstacles = \"$m/jacksboro-obstacles.geojson\"|" \
    -e 's|^\[vehicle\]$|[vehicle]\nalt_ref = "terrain"\nterrain_spacing = '"$SPACING"'|' \
    "$m/jacksboro.toml" > "$OUT/jacksboro-terrain.toml"
grep -q '^alt_ref = "terrain"' "$OUT/jacksboro-terrain.toml" || { echo "fly-terrain: no [vehicle] table in jacksboro.toml" >&2; exit 2; }
"$DHOLE" plan "$OUT/jacksboro-terrain.toml" --out "$OUT" --quiet --no-render || exit 1
start=$(date +%s)
# shellcheck disable=SC2086
DHOLE="$DHOLE" "$ROOT/sitl/fly.py" --plan "$OUT/plan.json" --tlog "$OUT/flight.tlog" \
    --speedup "$SPEEDUP" --timeout-s 2400 --serve-terrain --param "TERRAIN_SPACING=$SPACING" \
    ${FLY_ARGS:-} 2>"$OUT/fly.log" \
    || { echo "fly-terrain: flight failed, see $OUT/fly.log" >&2; exit 1; }
echo "flown in $(( $(date +%s) - start )) s of wall clock"
DHOLE="$DHOLE" "$ROOT/sitl/terrain_targets.py" --plan "$OUT/plan.json" --tlog "$OUT/flight.tlog" > "$OUT/targets.txt"
targets=$?
tail -2 "$OUT/targets.txt"
"$DHOLE" track "$OUT/flight.tlog" --plan "$OUT/plan.json" --flat-ground-sim -o "$OUT/track.png" | tee "$OUT/track.txt"
track=${PIPESTATUS[0]}
echo "terrain_targets exit $targets, dhole track exit $track"
[ "$targets" = 0 ] && [ "$track" = 0 ]
