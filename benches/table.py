#!/usr/bin/env python3
"""Turn the outputs of benches/table.sh into the one performance table."""

import json
import sys
from statistics import median
from pathlib import Path

from timing_table import cyclictest_summary


def missing(out, name):
    """The reason a part was not measured, or None if it was."""
    p = out / f"{name}-missing.txt"
    return p.read_text().strip() if p.exists() else None


def main():
    out, duration, lockstep_steps = Path(sys.argv[1]), sys.argv[2], sys.argv[3]
    rounds = int(sys.argv[4])
    meta = dict(line.split("=", 1) for line in (out / "meta.txt").read_text().splitlines())
    core = json.loads((out / "core.json").read_text())
    rows = [
        ("one model evaluation (`evaluate_into`, fused)", f"{core['evaluate_ns']:.0f} ns", ""),
        ("one RK4 step at 1 ms", f"{core['rk4_step_ns']:.0f} ns",
         f"{core['rk4_per_evaluate']:.2f} evaluations"),
        (f"offline `simulate` loop per step ({core['offline_duration_s']:.0f} s minus "
         f"{core['offline_short_s']:.0f} s run, CSV of every channel)",
         f"{core['offline_step_ns']:.0f} ns",
         f"{core['offline_per_rk4']:.2f}× the RK4 step"),
        (f"offline `simulate` {core['offline_duration_s']:.0f} s run, CSV of every channel",
         f"{core['offline_wall_s'] * 1e3:.0f} ms",
         f"{core['offline_real_time_factor']:.0f}× real time"),
        ("offline loop without CSV (trace only)",
         f"{core['offline_no_csv_step_ns']:.0f} ns per step",
         f"{core['offline_no_csv_real_time_factor']:.0f}× real time"),
        ("offline loop recording nothing",
         f"{core['offline_bare_step_ns']:.0f} ns per step",
         f"{core['offline_bare_per_rk4']:.2f}× the RK4 step (road and grip sampled at every stage)"),
        ("formatting one CSV row on one thread (the writer's work per step)",
         f"{core['csv_row_format_ns']:.0f} ns",
         f"{core['csv_numbers_per_row']} numbers, {core['csv_row_bytes']:.0f} bytes; "
         f"{core['csv_row_format_ns'] / core['csv_numbers_per_row']:.1f} ns per number"),
        ("writing one CSV row's bytes to a new file (the writer's page-cache writes)",
         f"{core['csv_row_write_best_ns']:.0f} ns",
         f"best of the runs; median {core['csv_row_write_median_ns']:.0f} ns "
         f"({core['csv_row_write_median_ns'] / core['csv_row_bytes']:.2f} ns per byte)"),
        (f"best `simulate` with a CSV of every channel can do on {core['cores']:.0f} cores",
         f"{core['offline_csv_bound_step_ns']:.0f} ns per step",
         f"{core['offline_csv_bound_real_time_factor']:.0f}× real time: "
         "(loop without CSV + one row's formatting + its best write) / cores"),
        (f"one linear step (22 states, 6 inputs, {core['linear_kernel']} kernel)",
         f"{core['linear_step_ns']:.0f} ns", f"{core['linear_step_ns'] / core['rk4_step_ns']:.2f}× the RK4 step"),
    ]
    why = missing(out, "loop")
    if why:
        rows.append(("1 kHz loop wake-up p50 / cyclictest p50", "not measured", why))
    else:
        ct = [cyclictest_summary(out / f"cyclictest-{r}.txt") for r in range(rounds + 1)]
        runs = [json.loads((out / f"run-{r}.json").read_text()) for r in range(rounds)]
        loop = [run["wake_latency"]["p50_us"] for run in runs]
        ratios = [loop[r] / ((ct[r]["p50_us"] + ct[r + 1]["p50_us"]) / 2) for r in range(rounds)]
        overruns = sum(run["overruns"]["overruns"] for run in runs)
        periods = sum(run["periods"] for run in runs)
        floor = [c["p50_us"] for c in ct]
        rows += [
            (f"1 kHz cyclictest wake-up p50 ({rounds + 1} runs)",
             f"{median(floor):.1f} µs", f"runs {min(floor):.1f}–{max(floor):.1f} µs; "
             f"p99 {median([c['p99_us'] for c in ct]):.0f} µs"),
            (f"1 kHz halfcar loop wake-up p50 ({rounds} runs)", f"{median(loop):.1f} µs",
             f"runs {min(loop):.1f}–{max(loop):.1f} µs; p99 "
             f"{median([run['wake_latency']['p99_us'] for run in runs]):.0f} µs; "
             f"{overruns} overruns in {periods} periods"),
            ("1 kHz loop wake-up p50 / cyclictest p50", f"{median(ratios):.2f}",
             f"median of {rounds} alternations (each run against the cyclictest runs around it), "
             f"{min(ratios):.2f}–{max(ratios):.2f}"),
        ]
    ls_runs = int(sys.argv[5])
    ls = [json.loads((out / f"lockstep-{r}.json").read_text()) for r in range(ls_runs)]
    server = [json.loads((out / f"lockstep-server-{r}.json").read_text()) for r in range(ls_runs)]
    rate = [run["steps_per_second"] / 1e3 for run in ls]
    p50 = [run["round_trip"]["p50_us"] for run in ls]
    rows += [
        ("lock-step round trip, 1 step per request",
         f"{median(rate):.0f}k steps/s",
         f"median of {ls_runs} runs of {ls[0]['steps']} steps, {min(rate):.0f}k–{max(rate):.0f}k; "
         f"round trip p50 {median(p50):.2f} µs, p99 {median([r['round_trip']['p99_us'] for r in ls]):.1f} µs, "
         f"mean {median([r['round_trip']['mean_us'] for r in ls]):.2f} µs; server step "
         f"{median([s['step_compute']['p50_us'] for s in server]) * 1e3:.0f} ns p50"),
    ]
    why = missing(out, "embedded")
    if why:
        rows.append(("RK4 step on the firmware, QEMU instructions", "not measured", why))
    else:
        for line in (out / "embedded.txt").read_text().splitlines():
            name, rest = line.split(":", 1)
            rows.append((f"RK4 step on {name}, QEMU `-icount`", rest.split("instructions")[0].strip() + " instructions", ""))
    print(f"Measured {meta['date']} at commit `{meta['commit']}` ({meta['machine']}; load average "
          f"{meta['load_before']} before, {meta['load_after']} after; loop runs {duration} s in {rounds} pieces, "
          f"{sys.argv[5]} × {lockstep_steps} lock-step steps{', --quick' if core['quick'] else ''}):\n")
    print("| figure | value | ratio / notes |")
    print("|---|---|---|")
    for r in rows:
        print(f"| {r[0]} | {r[1]} | {r[2]} |")


if __name__ == "__main__":
    main()
