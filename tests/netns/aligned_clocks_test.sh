#!/usr/bin/env bash
# SPDX-License-Identifier: MIT
# Aligned clocks across hosts (tests/netns/netns.sh): two server hosts, a render node and a source host on
# a private bridge. Each server has the same two clock destinations to the node, one on `delivery clock
# 50 delay 1 align realtime` and one without `align realtime`, and both are fed CMU 01_01 by one `animera
# play` on the source host sending every datagram to each (`--to A,B`: one session, the same frames).
# The node records all four outputs (`animera record --listen`). Checked (tests/netns/check_aligned.py):
# aligned, the two servers' frames of each wall-clock tick carry the same pose instant (within 2 ms, the
# bound of the loopback test AlignedClock.*) and the same SMPTE timecode (`--timecode 50`: the tick's
# grid instant's), and leave within 1 ms of the grid (median); without align,
# each server's frames leave at its own phase and carry the pose instant of that phase, not the grid's.
# Usage: aligned_clocks_test.sh ANIMERA_BINARY CAPTURE.bvh TESTS_DIR
set -euo pipefail
animera=$1
capture=$2
tests=$3
frames=360
python=/usr/bin/python3
source "$tests/netns/netns.sh"
netns_require || exit 77
dir=$(mktemp -d)
netns_begin server1 server2 node source
netns_deadline 50
trap 'netns_end; [ -n "${KEEP:-}" ] || rm -rf "$dir"' EXIT


node=$(netns_addr4 node)
clock="stream capture character humanik delivery clock 50 delay 1"
pids=()
n=0
for server in server1 server2; do
  n=$((n + 1))  # server N sends to the node's ports 479N1 (aligned) and 479N2 (not)
  netns_spawn "$server" "$animera" serve --ingress "$(netns_addr4 $server):47800" --subscribers 127.0.0.1:0 --no-display --timecode 50 \
    --duration 30 --destination "$node:479${n}1 $clock align realtime; $node:479${n}2 $clock" > "$dir/$server" 2>&1
  pids+=($NETNS_PID)
  sleep 0.007  # started 7 ms apart, as on loopback: unaligned clocks need not tick together
done
for server in server1 server2; do netns_wait_for "$dir/$server" "kernel"; done
record() {  # file, port
  netns_spawn node "$animera" record --out "$dir/$1" --listen "$node:$2" --duration 30 > "$dir/$1.out"
  pids+=($NETNS_PID)
}
for n in 1 2; do
  record "s$n-aligned.rec" "479${n}1"
  record "s$n-free.rec" "479${n}2"
done
for n in 1 2; do  # each recorder bound before the first frame
  netns_wait_for "$dir/s$n-aligned.rec.out" "record: listening"
  netns_wait_for "$dir/s$n-free.rec.out" "record: listening"
done
netns_exec source "$animera" play "$capture" --to "$(netns_addr4 server1):47800,$(netns_addr4 server2):47800" \
  --stream capture --frames "$frames" --fps 120 --quiet
sleep 0.5  # the clocks' last ticks (delay 1: 20 ms at 50 Hz) and their way to the node
kill -TERM "${pids[@]}"  # the servers and recorders run until now; their 30 s --duration only bounds them
wait "${pids[@]}"
for rec in "$dir"/*.rec; do "$animera" dump "$rec" --csv > "${rec%.rec}.csv" 2> /dev/null; done  # (warns: no names)
"$python" "$tests/netns/check_aligned.py" "$dir/s1-aligned.csv" "$dir/s2-aligned.csv" "$dir/s1-free.csv" "$dir/s2-free.csv"
