#!/usr/bin/env python3
# SPDX-License-Identifier: MIT
"""Two builds measured alternately on the same machine, so a shared machine's drift falls on both:
engine_bench's cases (Google Benchmark, median of its repetitions) and `animera bench latency`'s
server stage and round trip, each round running the old build then the new one. Prints the median of
the rounds for each side and new/old, then one JSON object.

  bench/ab_compare.py OLD_BUILD_DIR NEW_BUILD_DIR [--rounds N] [--latency-seconds S] [--filter REGEX]

A build directory holds bench/engine_bench and src/animera (or src/cli/animera).
"""
import argparse
import json
import os
import statistics
import subprocess
import sys


def animera(build):
    for path in ("src/animera", "src/cli/animera"):
        if os.path.exists(os.path.join(build, path)):
            return os.path.join(build, path)
    sys.exit("no animera binary in " + build)


def engine_bench(build, pattern):
    out = subprocess.run([os.path.join(build, "bench/engine_bench"), "--benchmark_filter=" + pattern,
                          "--benchmark_repetitions=5", "--benchmark_report_aggregates_only=true",
                          "--benchmark_format=json"], check=True, capture_output=True, text=True).stdout
    return {b["run_name"]: b["real_time"] for b in json.loads(out)["benchmarks"] if b.get("aggregate_name") == "median"}


def latency(build, seconds):
    out = subprocess.run([animera(build), "bench", "latency", "--seconds", str(seconds)], check=True,
                         capture_output=True, text=True).stdout
    report = json.loads(out.strip().splitlines()[-1])
    return {"server stage p50 (us)": report["stages"]["server"]["p50"],
            "server stage p99 (us)": report["stages"]["server"]["p99"],
            "round trip p50 (us)": report["server"]["p50"],
            "round trip / raw p50": report["ratio"]["p50"]}


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("old")
    parser.add_argument("new")
    parser.add_argument("--rounds", type=int, default=5)
    parser.add_argument("--latency-seconds", type=float, default=5)
    parser.add_argument("--filter", default="FramePath|Verify|CheckRotations|Retarget/")
    a = parser.parse_args()
    samples = {"old": {}, "new": {}}
    for r in range(a.rounds):
        for side, build in (("old", a.old), ("new", a.new)):
            figures = engine_bench(build, a.filter)
            if a.latency_seconds > 0:
                figures.update(latency(build, a.latency_seconds))
            for k, v in figures.items():
                samples[side].setdefault(k, []).append(v)
            print("round %d %s: %s" % (r + 1, side, ", ".join("%s %.3g" % kv for kv in sorted(figures.items()))), flush=True)
    result = {}
    print("%-28s %12s %12s %9s" % ("median of %d rounds" % a.rounds, "old", "new", "new/old"))
    for k in sorted(samples["old"]):
        if k not in samples["new"]:
            continue
        old, new = statistics.median(samples["old"][k]), statistics.median(samples["new"][k])
        result[k] = {"old": old, "new": new, "ratio": new / old if old else None,
                     "old_rounds": samples["old"][k], "new_rounds": samples["new"][k]}
        print("%-28s %12.4g %12.4g %9.3f" % (k, old, new, new / old if old else float("nan")))
    print(json.dumps({"benchmark": "ab_compare", "rounds": a.rounds, "old": a.old, "new": a.new, "figures": result}))


main()
