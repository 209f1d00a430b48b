#!/usr/bin/env bash
# SPDX-License-Identifier: MIT
# System calls per frame on the server's frame path, at a low and a high frame rate: runs
# `animera serve` under `strace -c -f`, offers it a fixed load with `animera bench throughput --to`
# and divides the server's receive, send and wait calls by the frames. At the low rate one stream to one
# subscriber, every frame waking the server alone; at the high rate 32 streams, one subscriber each,
# whose frames arrive in batches (one stream's frames in one batch would be coalesced to the newest).
# Usage: bench/syscalls.sh [ANIMERA_BINARY] [LOW_FPS] [HIGH_FPS]     (needs strace)
set -euo pipefail
animera=${1:-build/src/animera}
low=${2:-1000}
high=${3:-50000}
command -v strace >/dev/null || { echo "syscalls.sh: strace is not installed (apt-get install strace)" >&2; exit 1; }
dir=$(mktemp -d)
trap 'rm -rf "$dir"' EXIT

measure() {  # frames per second, streams
  local rate=$1 streams=$2 port=$((48000 + RANDOM % 2000)) seconds=2
  strace -c -f -o "$dir/strace" "$animera" serve --ingress 127.0.0.1:$port --subscribers 127.0.0.1:$((port + 1)) \
    --quiet --no-display --duration 4 > /dev/null 2>&1 &
  local pid=$!
  sleep 1
  "$animera" bench throughput --to 127.0.0.1:$port --rate "$rate" --seconds $seconds --streams "$streams" > "$dir/load"
  wait $pid || true
  local frames
  frames=$(awk -v r="$rate" -v s="$seconds" 'BEGIN { printf "%d", r * s }')
  awk -v f="$frames" -v rate="$rate" -v load="$(cat "$dir/load")" '
    $NF ~ /^(recvmmsg|sendmmsg|epoll_wait|epoll_pwait|recvfrom|sendto|recvmsg|sendmsg)$/ { calls[$NF] = $4; total += $4 }
    END {
      printf "%d fps: %.3f system calls per frame (", rate, total / f;
      sep = ""; for (c in calls) { printf "%s%s %.3f", sep, c, calls[c] / f; sep = ", " }
      printf ")   load: %s\n", load
    }' "$dir/strace"
}

measure "$low" 1
measure "$high" 32
