#!/usr/bin/env bash
# Timing benchmarks of the real-time host on this 2-core machine; figures,
# not pass/fail. Prints one table (benches/timing_table.py).
#
#   benches/run-timing.sh            # 30 s per loop run
#   DURATION=60 benches/run-timing.sh
#   benches/run-timing.sh --scenario examples/bump.toml --params examples/stiff-rear.toml
#                                    # extra options go to every `halfcar run`
#
# For each rate (1 kHz, 10 kHz): cyclictest (Debian rt-tests: the OS floor)
# and `halfcar run`, back to back in the same invocation, both SCHED_FIFO 80
# pinned to CPU 1, with a `halfcar client monitor` on CPU 0 (event wake-up at
# 1 kHz, busy-poll at 10 kHz). Then the lock-step round trip (server CPU 1,
# client CPU 0). Needs root for FIFO/mlock (degrades with warnings otherwise).
set -euo pipefail
cd "$(dirname "$0")/.."
RUN_ARGS=("$@")
DURATION=${DURATION:-30}
LOCKSTEP_STEPS=${LOCKSTEP_STEPS:-200000}
OUT=${OUT:-target/timing}
mkdir -p "$OUT"
cargo build --release -q -p halfcar
B=target/release/halfcar
command -v cyclictest >/dev/null || { echo "cyclictest missing: apt-get install rt-tests" >&2; exit 1; }

for rate in 1000 10000; do
    period_us=$((1000000 / rate))
    echo "== cyclictest ${rate} Hz, ${DURATION} s" >&2
    cyclictest -m -q -p 80 -a 1 -t 1 -i "$period_us" -D "${DURATION}s" -N -h 2000000 \
        | awk '/^#/ || $2 != 0' > "$OUT/cyclictest-$rate.txt"  # the non-empty 1 ns buckets
    if [ "$rate" = 1000 ]; then wait_mode=event; else wait_mode=poll; fi
    echo "== halfcar run ${rate} Hz + client ($wait_mode), ${DURATION} s" >&2
    prefix="bench-$rate-$$"
    $B run "${RUN_ARGS[@]}" --rate "$rate" --cpu 1 --priority 80 --duration "$DURATION" --service-prefix "$prefix" \
        --json --quiet > "$OUT/run-$rate.json" &
    model=$!
    sleep 0.5
    $B client --service-prefix "$prefix" --cpu 0 --json monitor --wait "$wait_mode" \
        --duration "$((DURATION - 1))" --quiet > "$OUT/client-$rate.json"
    wait "$model"
done

echo "== lock-step, ${LOCKSTEP_STEPS} steps" >&2
prefix="bench-lockstep-$$"
$B run "${RUN_ARGS[@]}" --lock-step --cpu 1 --priority 80 --service-prefix "$prefix" --json --quiet > "$OUT/lockstep-server.json" &
server=$!
$B client --service-prefix "$prefix" --cpu 0 --json lock-step --steps "$LOCKSTEP_STEPS" > "$OUT/lockstep.json"
kill -TERM "$server"; wait "$server"

python3 benches/timing_table.py "$OUT" "$DURATION"
