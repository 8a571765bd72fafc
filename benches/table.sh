#!/usr/bin/env bash
# The whole performance table (docs/performance.md) in one run, with the
# ratios measured side by side in that run, the date, commit and load.
# Figures, not pass/fail.
#
#   benches/table.sh           # 8 alternations of 6 s loop runs, 5 runs of 200 000 lock-step steps, QEMU icounts (~3 min)
#   benches/table.sh --quick   # every row with short runs (rough figures; tests/bench_table.rs)
#   DURATION=60 ROUNDS=10 LOCKSTEP_RUNS=9 benches/table.sh   # total loop time [s], alternations, lock-step runs
#
# Rows: the core (target/release/examples/table: evaluation, RK4 step,
# linear step, offline `simulate` loop with CSV of every channel); the 1 kHz
# loop against cyclictest (alternating cyclictest and `halfcar run` with a
# monitor client, each SCHED_FIFO 80 on CPU 1, cyclictest first and last:
# each run's median against the mean of the two cyclictest medians around
# it, and the median of those ratios); the lock-step round trip
# (server CPU 1 at SCHED_FIFO 80, client CPU 0 at 70, 1 step per
# request; the median of LOCKSTEP_RUNS runs and their range); the firmware's
# instructions per RK4 step on both QEMU machines (tests/embedded_qemu.rs).
# A tool that is missing (cyclictest, qemu-system-arm) leaves its row
# "not measured" with the reason. Needs root for SCHED_FIFO and mlock
# (degrades with warnings otherwise). HALFCAR_TABLE_NO_BUILD=1 uses the
# binaries already in target/release.
set -euo pipefail
cd "$(dirname "$0")/.."
QUICK=""
if [ "${1:-}" = "--quick" ]; then QUICK=--quick; fi
if [ -n "$QUICK" ]; then
    DURATION=${DURATION:-2}; ROUNDS=${ROUNDS:-1}; LOCKSTEP_STEPS=${LOCKSTEP_STEPS:-20000}; LOCKSTEP_RUNS=${LOCKSTEP_RUNS:-1}
else
    DURATION=${DURATION:-48}; ROUNDS=${ROUNDS:-8}; LOCKSTEP_STEPS=${LOCKSTEP_STEPS:-200000}; LOCKSTEP_RUNS=${LOCKSTEP_RUNS:-5}
fi
OUT=${OUT:-target/table}
mkdir -p "$OUT"
rm -f "$OUT"/*-missing.txt "$OUT"/cyclictest-*.txt "$OUT"/run-*.json "$OUT"/lockstep*.json  # a previous run's
if [ -z "${HALFCAR_TABLE_NO_BUILD:-}" ]; then
    cargo build --release -q -p halfcar
    cargo build --release -q -p halfcar-suite --example table
fi
B=target/release/halfcar
{
    echo "date=$(date -u +%Y-%m-%dT%H:%M:%SZ)"
    echo "commit=$(git rev-parse --short HEAD 2>/dev/null || echo unknown)$(git diff --quiet HEAD 2>/dev/null || echo +changes)"
    echo "machine=$(nproc) CPUs, $(uname -sr)"
    echo "load_before=$(cut -d' ' -f1-3 /proc/loadavg)"
} > "$OUT/meta.txt"

echo "== core (evaluation, RK4, linear, offline loop)" >&2
target/release/examples/table $QUICK > "$OUT/core.json"

if command -v cyclictest >/dev/null; then
    # Alternations, short enough that the VM's drifting wake-up latency (it
    # moves by 10-20% over tens of seconds) hits both alike: cyclictest,
    # loop, cyclictest, loop, ..., cyclictest. Each loop run is compared
    # with the mean of the cyclictest runs just before and after it.
    piece=$(awk "BEGIN { d = $DURATION / $ROUNDS; print (d < 2 ? 2 : d) }")
    for r in $(seq 0 "$ROUNDS"); do
        echo "== 1 kHz: cyclictest $r, ${piece} s" >&2
        cyclictest -m -q -p 80 -a 1 -t 1 -i 1000 -D "${piece}s" -N -h 2000000 \
            | awk '/^#/ || $2 != 0' > "$OUT/cyclictest-$r.txt"  # the non-empty 1 ns buckets
        [ "$r" = "$ROUNDS" ] && break
        echo "== 1 kHz: halfcar run $r, ${piece} s" >&2
        prefix="table-1k-$$-$r"
        $B run --rate 1000 --cpu 1 --priority 80 --duration "$piece" --service-prefix "$prefix" \
            --json --quiet > "$OUT/run-$r.json" &
        model=$!
        sleep 0.5
        $B client --service-prefix "$prefix" --cpu 0 --json monitor --wait event \
            --duration "$(awk "BEGIN { print $piece - 1 }")" --quiet > "$OUT/client-$r.json"
        wait "$model"
    done
else
    echo "cyclictest missing (apt-get install rt-tests)" > "$OUT/loop-missing.txt"
fi

# Several runs, each with a server of its own: one run's steps per second
# moves by ±5% on this VM; the table gives the median and the range.
for r in $(seq 0 $((LOCKSTEP_RUNS - 1))); do
    echo "== lock-step $r, ${LOCKSTEP_STEPS} steps" >&2
    benches/lockstep-once.sh "$B" "$LOCKSTEP_STEPS" "$OUT/lockstep-server-$r.json" "$OUT/lockstep-$r.json" \
        --priority 70
done

if [ -n "$QUICK" ]; then
    echo "skipped (--quick)" > "$OUT/embedded-missing.txt"
elif command -v qemu-system-arm >/dev/null; then
    echo "== firmware on QEMU (instructions per RK4 step)" >&2
    cargo test --release -q --test embedded_qemu instructions_per_rk4_step -- --nocapture 2>/dev/null \
        | grep "instructions per RK4 step" > "$OUT/embedded.txt" || true
    [ -s "$OUT/embedded.txt" ] || echo "tests/embedded_qemu.rs printed no count (run it with --nocapture)" > "$OUT/embedded-missing.txt"
else
    echo "qemu-system-arm missing (.ci/setup.d/30-embedded.sh)" > "$OUT/embedded-missing.txt"
fi
echo "load_after=$(cut -d' ' -f1-3 /proc/loadavg)" >> "$OUT/meta.txt"

python3 benches/table.py "$OUT" "$DURATION" "$LOCKSTEP_STEPS" "$ROUNDS" "$LOCKSTEP_RUNS"
