#!/usr/bin/env bash
# Start ArduCopter SITL at a mission's home, plan the mission, upload it with
# --verify (mission, fence and rally points), and download it back.
#   sitl/arducopter.sh [MISSION.toml]          (default: missions/paper.toml)
# See sitl/README.md for the environment variables.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
MISSION="${1:-${MISSION:-$ROOT/missions/paper.toml}}"
DHOLE="${DHOLE:-$ROOT/target/debug/dhole}"
SITL="${DHOLE_SITL:-$ROOT/../shared/sitl/arducopter}"
NAME="$(basename "$MISSION" .toml)"
OUT="${OUT:-$ROOT/out/sitl/$NAME}"
INSTANCE="${SITL_INSTANCE:-0}"
SPEEDUP="${SPEEDUP:-10}"
BOOT_WAIT="${BOOT_WAIT:-5}"

[ -x "$DHOLE" ] || { echo "sitl: $DHOLE not found; run 'cargo build' or set DHOLE" >&2; exit 2; }
[ -x "$SITL" ] || { echo "sitl: no SITL binary at $SITL: set DHOLE_SITL to your arducopter SITL binary" >&2; exit 2; }
[ -f "$MISSION" ] || { echo "sitl: $MISSION not found" >&2; exit 2; }
DEFAULTS="${DHOLE_SITL_DEFAULTS:-$(dirname "$SITL")/copter.parm}"
defaults=()
[ -f "$DEFAULTS" ] && defaults=(--defaults "$DEFAULTS")

mkdir -p "$OUT"
"$DHOLE" plan "$MISSION" --out "$OUT" --quiet --no-render
# The planned home, [lat, lon, alt AMSL], from the QGroundControl .plan.
home="$(tr -d ' \n\t' < "$OUT/mission.plan" | grep -o '"plannedHomePosition":\[[^]]*\]' | sed 's/.*\[\(.*\)\]/\1/')"
[ -n "$home" ] || { echo "sitl: no plannedHomePosition in $OUT/mission.plan" >&2; exit 2; }

SERIAL0=$((5760 + 10 * INSTANCE))
SERIAL1=$((5762 + 10 * INSTANCE))
RUN="$(mktemp -d)"
SIM_PID=""
stop() {
    # SITL does not exit when its clients leave: stop it by its id.
    [ -n "$SIM_PID" ] && kill "$SIM_PID" 2>/dev/null && wait "$SIM_PID" 2>/dev/null
    rm -rf "$RUN"
}
trap stop EXIT

echo "sitl: ArduCopter SITL instance $INSTANCE at $home (log: $OUT/arducopter-sitl.log)" >&2
(cd "$RUN" && exec "$SITL" --model + --speedup "$SPEEDUP" -I "$INSTANCE" -w \
    --home "$home,0" ${defaults[@]+"${defaults[@]}"}) >"$OUT/arducopter-sitl.log" 2>&1 &
SIM_PID=$!
# The simulation runs only while a client holds SERIAL0: this script does.
for _ in $(seq 1 100); do
    exec 3<>"/dev/tcp/127.0.0.1/$SERIAL0" 2>/dev/null && break
    kill -0 "$SIM_PID" 2>/dev/null || { echo "sitl: SITL exited, see $OUT/arducopter-sitl.log" >&2; exit 3; }
    sleep 0.2
done
# A GPS fix and an EKF origin take some seconds of simulated time.
sleep "$BOOT_WAIT"

ADDR="tcpout:127.0.0.1:$SERIAL1"
"$DHOLE" upload "$OUT/mission.plan" --connect "$ADDR" --verify --wait-ms 30000
"$DHOLE" download --connect "$ADDR" -o "$OUT/arducopter-downloaded.plan" --wait-ms 30000
echo "sitl: downloaded to $OUT/arducopter-downloaded.plan" >&2
if [ "${KEEP:-0}" = 1 ]; then
    echo "sitl: SITL keeps running; a ground station can connect to tcp:127.0.0.1:$((5763 + 10 * INSTANCE)). Ctrl-C stops it." >&2
    wait "$SIM_PID"
fi
