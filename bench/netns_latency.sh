#!/usr/bin/env bash
# SPDX-License-Identifier: MIT
# Capture-to-receive latency to a render node through network namespaces (tests/netns/netns.sh), native
# unicast against DDS in the same run: one server host with two destinations for the same output (a
# unicast TargetFrame destination to the node, and a `destination dds`), `animera play` of CMU 01_01 into
# it, and on the node `animera record --listen` and `animera dds-listen` taking both at once. Each frame's
# latency is its arrival (the node's CLOCK_MONOTONIC at the receive, or at the DDS reader's wake) minus
# its capture time (the player's CLOCK_MONOTONIC): the hosts are namespaces of one machine, so one clock.
# Prints, per path, the frames received and the latency's p50/p99/max, and DDS / native of the p50 over the
# frames both received. As root; not a test.
# Usage: bench/netns_latency.sh [ANIMERA] [FRAMES] [FPS]   (default build/src/animera, 1200, 120)
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
animera=${1:-$here/../build/src/animera}
frames=${2:-1200}
fps=${3:-120}
capture=$(dpkg -L assimp-testmodels | grep '/01_01.bvh$' | head -1)
source "$here/../tests/netns/netns.sh"
netns_require || exit 77
dir=$(mktemp -d)
netns_begin server node
trap 'netns_end; rm -rf "$dir"' EXIT


netns_dds_on_eth0 "$dir"  # discovery across the bridge, not loopback
node=$(netns_addr4 node)
seconds=$(( frames / fps + 4 ))
output="stream capture character humanik"
netns_exec server "$animera" serve --ingress 127.0.0.1:0 --subscribers 127.0.0.1:0 --no-display --duration $((seconds + 2)) \
  --destination "$node:47990 $output; dds topic bench_poses $output" > "$dir/serve" 2>&1 &
pids=($!)
netns_wait_for "$dir/serve" "kernel"
ingress=$(sed -n 's/^  ingress \(127\.0\.0\.1:[0-9]*\).*/\1/p' "$dir/serve")
netns_exec node "$animera" record --out "$dir/native.rec" --listen "$node:47990" --duration "$seconds" --quiet &
pids+=($!)
netns_exec node "$animera" dds-listen --topic bench_poses --csv --duration "$seconds" --quiet > "$dir/dds.csv" &
pids+=($!)
sleep 1.5  # discovery done before the first frame
netns_exec server "$animera" play "$capture" --to "$ingress" --stream capture --frames "$frames" --fps "$fps" --quiet
wait "${pids[@]}"
"$animera" dump "$dir/native.rec" --csv > "$dir/native.csv" 2> /dev/null  # (warns: no description names the joints)
echo "netns latency: $frames frames of $(basename "$capture") at $fps fps onto humanik, server host -> node host," \
  "load $(cut -d' ' -f1-3 /proc/loadavg), $(date -u +%FT%TZ)"
/usr/bin/python3 - "$dir/native.csv" "$dir/dds.csv" "$frames" << 'PY'
import csv
import sys


def latencies(path):
    """sequence -> arrival - capture (us), from the first row of each frame."""
    got = {}
    with open(path) as f:
        for r in csv.DictReader(f):
            got.setdefault(int(r["sequence"]), (int(r["arrival_ns"]) - int(r["capture_time_ns"])) / 1e3)
    return got


def quantile(values, q):
    values = sorted(values)
    return values[min(len(values) - 1, int(q * len(values)))]


native, dds, played = latencies(sys.argv[1]), latencies(sys.argv[2]), int(sys.argv[3])
both = sorted(set(native) & set(dds))
for name, got in (("native unicast", native), ("dds", dds)):
    mine = [got[s] for s in both]
    print(f"{name:15s} received {len(got):5d} of {played}  latency us over the {len(both)} both got: "
          f"p50 {quantile(mine, 0.5):8.1f}  p99 {quantile(mine, 0.99):8.1f}  max {max(mine):8.1f}")
print(f"dds / native: p50 {quantile([dds[s] for s in both], 0.5) / quantile([native[s] for s in both], 0.5):.2f}x, "
      f"p99 {quantile([dds[s] for s in both], 0.99) / quantile([native[s] for s in both], 0.99):.2f}x")
PY
grep "dds topic" "$dir/serve" || true
