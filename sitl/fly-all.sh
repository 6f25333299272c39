#!/usr/bin/env bash
# Fly missions in ArduCopter SITL and judge each flown track with
# `dhole track`: plan, upload with --verify, fly in AUTO, record the .tlog
# (sitl/fly.py), judge it against the plan. Prints one summary line per
# mission with the flown time on the vehicle clock.
#
#   DHOLE_SITL=/path/to/arducopter sitl/fly-all.sh [MISSION.toml ...]
#
# Defaults to paper.toml, paper-nofly.toml and jacksboro.toml (the last is
# about 25 minutes of simulated flight: 5 minutes of wall clock at the
# ~5x a shared two-core machine sustains). SPEEDUP (default 40) and OUT
# (default out/sitl-flights) can be set; FLY_ARGS passes options to fly.py
# (e.g. --no-verify). Exit 0 when every track passed.
set -uo pipefail
ROOT="$(cd "$(dirname "$0")/.." && pwd)"
DHOLE="${DHOLE:-$ROOT/target/debug/dhole}"
OUT="${OUT:-$ROOT/out/sitl-flights}"
SPEEDUP="${SPEEDUP:-40}"
[ -x "$DHOLE" ] || { echo "fly-all: $DHOLE not found; run 'cargo build' or set DHOLE" >&2; exit 2; }
[ $# -gt 0 ] || set -- "$ROOT/missions/paper.toml" "$ROOT/missions/paper-nofly.toml" "$ROOT/missions/jacksboro.toml"
mkdir -p "$OUT"
status=0
summary=()
for mission in "$@"; do
    name="$(basename "$mission" .toml)"
    dir="$OUT/$name"
    "$DHOLE" plan "$mission" --out "$dir" --quiet --no-render || { status=1; summary+=("$name: plan failed"); continue; }
    start=$(date +%s)
    # shellcheck disable=SC2086
    if ! DHOLE="$DHOLE" "$ROOT/sitl/fly.py" --plan "$dir/plan.json" --tlog "$dir/flight.tlog" \
        --speedup "$SPEEDUP" --timeout-s 2400 ${FLY_ARGS:-} 2>"$dir/fly.log"; then
        status=1; summary+=("$name: flight failed, see $dir/fly.log"); continue
    fi
    wall=$(( $(date +%s) - start ))
    "$DHOLE" track "$dir/flight.tlog" --plan "$dir/plan.json" --flat-ground-sim -o "$dir/track.png" | tee "$dir/track.txt"
    rc=${PIPESTATUS[0]}
    [ "$rc" = 0 ] || status=1
    flown="$(sed -n 's/^.*flight time  \([0-9.]*\) s take-off to touchdown.*/\1/p' "$dir/track.txt")"
    summary+=("$name: dhole track exit $rc, flown ${flown:-?} s take-off to touchdown (vehicle clock), ${wall} s wall")
done
printf '%s\n' "${summary[@]}"
exit $status
