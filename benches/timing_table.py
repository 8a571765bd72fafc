#!/usr/bin/env python3
"""Turn the outputs of benches/run-timing.sh into one Markdown table."""

import json
import sys
from pathlib import Path


def cyclictest_summary(path):
    """p50/p99/p99.9/max [µs] from a `cyclictest -N -h` histogram (1 ns
    buckets; `-N` matters: without it cyclictest truncates every latency to
    whole µs, which puts its median ~0.5 µs below the true one while the
    halfcar loop's is exact)."""
    hist, overflow, max_ns = [], 0, None
    for line in path.read_text().splitlines():
        if line.startswith("# Max Latencies:"):
            max_ns = int(line.split(":")[1].split()[0])
        elif line.startswith("# Histogram Overflows:"):
            overflow = int(line.split(":")[1].split()[0])
        elif line and not line.startswith("#"):
            parts = line.split()
            if len(parts) >= 2 and int(parts[1]):
                hist.append((int(parts[0]), int(parts[1])))
    total = sum(c for _, c in hist) + overflow

    def q(p):
        need, seen = p * total, 0
        for ns, c in hist:
            seen += c
            if seen >= need:
                return ns / 1000
        return max_ns / 1000  # in the overflow: at most the maximum

    return {"count": total, "p50_us": q(0.5), "p99_us": q(0.99), "p999_us": q(0.999),
            "max_us": max_ns / 1000}


def fmt(s):
    return f"{s['p50_us']:.1f} / {s['p99_us']:.1f} / {s['p999_us']:.1f} / {s['max_us']:.0f}"


def main():
    out, duration = Path(sys.argv[1]), sys.argv[2]
    rows = []
    for rate in (1000, 10000):
        ct = cyclictest_summary(out / f"cyclictest-{rate}.txt")
        run = json.loads((out / f"run-{rate}.json").read_text())
        cl = json.loads((out / f"client-{rate}.json").read_text())
        w = run["wake_latency"]
        ratio = lambda k: (w[k] / ct[k]) if ct[k] else float("nan")
        o = run["overruns"]
        rows += [
            (f"{rate} Hz: cyclictest wake-up (OS floor)", fmt(ct), f"n = {ct['count']}"),
            (f"{rate} Hz: halfcar wake-up", fmt(w),
             f"ratio to cyclictest p50 {ratio('p50_us'):.2f}, p99 {ratio('p99_us'):.2f}, max {ratio('max_us'):.2f}"),
            (f"{rate} Hz: step compute (per period)", fmt(run["compute"]), f"{run['steps']} steps"),
            (f"{rate} Hz: publish (loan+write+send)", fmt(run["publish"]), ""),
            (f"{rate} Hz: overruns", f"{o['overruns']} ({o['missed_periods']} periods missed, worst {o['worst_missed']})",
             f"{run['periods']} periods"),
            (f"{rate} Hz: state-to-client ({cl['wait']})", fmt(cl["latency"]),
             f"{cl['received']} received, {cl['samples_missed']} missed"),
        ]
    ls = json.loads((out / "lockstep.json").read_text())
    rows += [
        ("lock-step round trip (1 step/request)", fmt(ls["round_trip"]), f"{ls['steps_per_second']:.0f} steps/s"),
    ]
    print(f"Timing on this machine, {duration} s per loop run (p50 / p99 / p99.9 / max, µs):\n")
    print("| what | p50 / p99 / p99.9 / max [µs] | notes |")
    print("|------|------------------------------|-------|")
    for r in rows:
        print(f"| {r[0]} | {r[1]} | {r[2]} |")


if __name__ == "__main__":
    main()
