#!/usr/bin/env bash
# Two builds of halfcar side by side: alternate runs of each (A, B, A, B,
# ...) so that this VM's drift hits both alike, and print each one's
# medians and range. Figures, not pass/fail.
#
#   benches/ab.sh lockstep OLD NEW [ROUNDS] [CLIENT_OPTIONS...]
#       lock-step round trips, 200 000 steps per run
#       (benches/lockstep-once.sh: server on CPU 1 at SCHED_FIFO 80, client
#       on CPU 0 with CLIENT_OPTIONS, e.g. `--priority 70`); steps/s, round
#       trip p50 and mean, the server's step p50
#   benches/ab.sh simulate OLD NEW [ROUNDS] [SIMULATE_OPTIONS...]
#       the whole `halfcar simulate --duration 60` command (e.g.
#       `--no-plots`), wall time of the process [ms]
#
# OLD and NEW are halfcar binaries (copy target/release/halfcar aside
# before a change). ROUNDS defaults to 10.
set -euo pipefail
mode=${1:?lockstep or simulate}; old=${2:?old binary}; new=${3:?new binary}
rounds=${4:-10}; shift $(( $# < 4 ? $# : 4 ))
out=$(mktemp -d)
trap 'rm -rf "$out"' EXIT
for r in $(seq "$rounds"); do
    for side in A B; do
        bin=$old; [ "$side" = B ] && bin=$new
        case $mode in
        lockstep)
            "$(dirname "$0")/lockstep-once.sh" "$bin" 200000 "$out/server.json" "$out/client.json" "$@"
            python3 - "$side" "$out" >> "$out/rows" <<'PY'
import json, sys
side, out = sys.argv[1], sys.argv[2]
c = json.load(open(f"{out}/client.json"))
s = json.load(open(f"{out}/server.json"))
rt = c["round_trip"]
print(side, c["steps_per_second"] / 1e3, rt["p50_us"], rt.get("mean_us", float("nan")),
      s["step_compute"]["p50_us"] * 1e3)
PY
            ;;
        simulate)
            t0=$(date +%s%N)
            "$bin" simulate --duration 60 --out "$out/sim" --json "$@" > /dev/null
            t1=$(date +%s%N)
            echo "$side $(( (t1 - t0) / 1000 ))" | awk '{ print $1, $2 / 1000 }' >> "$out/rows"
            ;;
        *) echo "unknown mode $mode (lockstep or simulate)" >&2; exit 2 ;;
        esac
    done
done
python3 - "$mode" "$old" "$new" "$out/rows" <<'PY'
import sys
from statistics import median
mode, old, new, rows = sys.argv[1:]
data = {"A": [], "B": []}
for line in open(rows):
    side, *v = line.split()
    data[side].append([float(x) for x in v])
names = ["steps/s [k]", "round trip p50 [µs]", "mean [µs]", "server step p50 [ns]"] \
    if mode == "lockstep" else ["simulate, whole command [ms]"]
for side, binary in (("A", old), ("B", new)):
    cols = list(zip(*data[side]))
    parts = [f"{n} {median(c):.3g} ({min(c):.3g}–{max(c):.3g})" for n, c in zip(names, cols)]
    print(f"{side} {binary}: " + "; ".join(parts) + f"; {len(data[side])} runs")
PY
