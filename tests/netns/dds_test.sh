#!/usr/bin/env bash
# SPDX-License-Identifier: MIT
# The DDS output on real network stacks (tests/netns/netns.sh): a server host and two render nodes on a
# private bridge. `animera play` feeds the server a real capture; its `destination dds` publishes each
# frame as a Pose sample; `animera dds-listen` on each node finds the server's writer by Cyclone DDS's
# multicast discovery across the bridge and takes the samples. Checked (tests/netns/check_dds.py): both
# nodes get at least 99 % of the samples the server wrote, field for field identical per sequence, equal
# to `animera retarget` within 1e-4 rad.
# Usage: dds_test.sh ANIMERA_BINARY CAPTURE.bvh TESTS_DIR
set -euo pipefail
animera=$1
capture=$2
tests=$3
frames=600
topic=netns_poses
python=/usr/bin/python3
source "$tests/netns/netns.sh"
netns_require || exit 77
dir=$(mktemp -d)
netns_begin server node1 node2
netns_deadline 50
trap 'netns_end; [ -n "${KEEP:-}" ] || rm -rf "$dir"' EXIT


netns_dds_on_eth0 "$dir"  # discovery across the bridge, not loopback

# Every frame of a receive batch published, not only its newest: on a loaded machine frames come in
# twos, and the test compares what was written with what the nodes took.
echo "publish_every_frame on" > "$dir/serve.conf"
# The server and the listeners run until the play has ended (SIGTERM then, after which each writes its
# summary; their 30 s --duration only bounds them), however long discovery takes.
netns_spawn server "$animera" serve --config "$dir/serve.conf" --ingress 127.0.0.1:0 --subscribers 127.0.0.1:0 --no-display \
  --duration 30 --destination "dds topic $topic stream capture character humanik" > "$dir/serve" 2>&1
pids=($NETNS_PID)
netns_wait_for "$dir/serve" "kernel"
ingress=$(sed -n 's/^  ingress \(127\.0\.0\.1:[0-9]*\).*/\1/p' "$dir/serve")
for node in node1 node2; do
  netns_spawn "$node" "$animera" dds-listen --topic "$topic" --csv --duration 30 > "$dir/$node.csv" 2> "$dir/$node.err"
  pids+=($NETNS_PID)
done
# No frame before discovery has matched the ends: a best-effort writer's samples before then reach no
# one, and a fixed sleep (1.5 s here once) is a guess a loaded machine can beat. Each reader says when
# it has found the writer; the writer finds the readers from the same exchange, and the 0.5 s after
# covers the time between the two.
for node in node1 node2; do netns_wait_for "$dir/$node.err" "found 1 writer"; done
sleep 0.5
netns_exec server "$animera" play "$capture" --to "$ingress" --stream capture --frames "$frames" --fps 120 --quiet
sleep 0.5  # the last samples' way to the nodes
kill -TERM "${pids[@]}"
wait "${pids[@]}"
cat "$dir/node1.err" "$dir/node2.err"
written=$(sed -n "s/.*dds topic $topic: \([0-9]*\) samples written.*/\1/p" "$dir/serve")
"$animera" retarget --source "$capture" --target humanik --out "$dir/offline.csv" --quiet
"$python" "$tests/netns/check_dds.py" "$dir/node1.csv" "$dir/node2.csv" "$dir/offline.csv" "$frames" "${written:-0}"
