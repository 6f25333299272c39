#!/usr/bin/env bash
# Wall time of `dhole plan` as a whole process, the way a user runs it:
# median, min and max over N runs (default 21) of
#   dhole plan MISSION --quiet --no-render [EXTRA...]
# plus the same for /bin/true, what any process costs when timed this way.
#
# Usage: benches/plan-process.sh [N] [MISSION] [EXTRA...]
#   e.g. benches/plan-process.sh 41
#        benches/plan-process.sh 21 missions/paper.toml --profile paper
set -euo pipefail
cd "$(dirname "$0")/.."
n=${1:-21}
mission=${2:-missions/paper.toml}
shift $(( $# > 2 ? 2 : $# ))
cargo build --release --quiet
out=$(mktemp -d)
trap 'rm -rf "$out"' EXIT

# Median, min and max in ms of N runs of the command.
time_runs() {
    for _ in $(seq "$n"); do
        local start end
        start=$(date +%s%N)
        "$@" >/dev/null
        end=$(date +%s%N)
        echo $(( (end - start) / 1000 ))
    done | sort -n | awk '{ t[NR] = $1 } END {
        printf "median %.1f ms (min %.1f, max %.1f) of %d runs\n",
            t[int((NR + 1) / 2)] / 1000, t[1] / 1000, t[NR] / 1000, NR }'
}

echo "dhole plan $mission --quiet --no-render${*:+ $*}: $(time_runs ./target/release/dhole plan "$mission" --quiet --no-render --out "$out" "$@")"
echo "/bin/true: $(time_runs /bin/true)"
