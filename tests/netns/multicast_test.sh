#!/usr/bin/env bash
# SPDX-License-Identifier: MIT
# Multicast on real network stacks (tests/netns/netns.sh): a server host and two render nodes on a
# private bridge. `animera play` feeds the server a real capture; its multicast destination sends each
# frame once to the group out of eth0; `animera record` on each node joins the group without talking to
# the server, and a third recorder joins late. Checked (tests/netns/check_multicast.py): both nodes get
# at least 99 % of the frames the server sent, identical per sequence, equal to `animera retarget` within 1e-4 rad; the
# late joiner decodes a frame within 1 s; the server's eth0 sent one datagram per frame, not one per node.
# Usage: multicast_test.sh ANIMERA_BINARY CAPTURE.bvh TESTS_DIR [GROUP:PORT]
set -euo pipefail
animera=$1
capture=$2
tests=$3
group=${4:-239.255.77.1:47950}
frames=600
python=/usr/bin/python3
source "$tests/netns/netns.sh"
netns_require || exit 77
dir=$(mktemp -d)
netns_begin server node1 node2
netns_deadline 50
trap 'netns_end; [ -n "${KEEP:-}" ] || rm -rf "$dir"' EXIT

monotonic_ns() { "$python" -c 'import time; print(time.monotonic_ns())'; }
started=$(monotonic_ns)
since_start() { echo "$(( ($(monotonic_ns) - started) / 1000000 )) ms"; }  # for the log of a failure

# The server and the two nodes' recorders run until the play has ended (SIGTERM then; their 30 s
# --duration only bounds them), however long a loaded machine takes to start them.
netns_spawn server "$animera" serve --ingress 127.0.0.1:0 --subscribers 127.0.0.1:0 --no-display --duration 30 \
  --destination "$group stream capture character humanik interface eth0" > "$dir/serve" 2>&1
pids=($NETNS_PID)
netns_wait_for "$dir/serve" "kernel"
ingress=$(sed -n 's/^  ingress \(127\.0\.0\.1:[0-9]*\).*/\1/p' "$dir/serve")
for node in node1 node2; do
  netns_spawn "$node" "$animera" record --out "$dir/$node.rec" --listen "$group" --interface eth0 --duration 30 > "$dir/$node.out"
  pids+=($NETNS_PID)
done
# Both joined before the first frame: each says so once its socket is in the group, and the 0.5 s
# after (as long as this used to sleep in all) lets the kernel's membership report go out.
for node in node1 node2; do netns_wait_for "$dir/$node.out" "record: listening"; done
sleep 0.5
ip=""; [[ $group == \[* ]] && ip=Ip6  # the IP stack's counters: IPv4's or IPv6's
ip_counters() {  # fragments the server made, datagrams node1 reassembled and failed to
  echo "$(netns_ip_counter server ${ip}FragCreates) $(netns_ip_counter node1 ${ip}ReasmOKs) $(netns_ip_counter node1 ${ip}ReasmFails)"
}
read -r frag_before reasm_before fails_before <<< "$(ip_counters)"
tx_before=$(netns_tx_packets server)
play_began=$(since_start)
netns_exec server "$animera" play "$capture" --to "$ingress" --stream capture --frames "$frames" --fps 120 --quiet &
play=$!
sleep 2
late_start=$(monotonic_ns)
netns_exec node2 "$animera" record --out "$dir/late.rec" --listen "$group" --interface eth0 --duration 1.5 --quiet &
late=$!
wait "$play"
play_ended=$(since_start)
sleep 0.3
tx_after=$(netns_tx_packets server)
frag_tx=$(netns_ip_counter server ${ip}FragCreates)  # of those packets, the fragments of descriptions
kill -TERM "${pids[@]}"
wait "${pids[@]}" "$late"
read -r frag_after reasm_after fails_after <<< "$(ip_counters)"
# The frames the server sent: those it got while building the retarget (a loaded machine) never went.
sent=$(sed -n 's/^summary: .* \([0-9]*\) frames out.*/\1/p' "$dir/serve")
for rec in node1 node2 late; do "$animera" dump "$dir/$rec.rec" --csv > "$dir/$rec.csv"; done
# The descriptions node1 recorded, and their size (the listing's bytes column).
descriptions=$("$animera" dump "$dir/node1.rec" | awk '$4 == "OutputDescription" { n++; bytes = $3 } END { print n + 0, bytes + 0 }')
"$animera" retarget --source "$capture" --target humanik --out "$dir/offline.csv" --quiet
# A failure shows the server's log (its summary's drops) and when the play ran.
if ! "$python" "$tests/netns/check_multicast.py" "$dir/node1.csv" "$dir/node2.csv" "$dir/offline.csv" "$dir/late.csv" \
  "$late_start" "$frames" "$sent" $((tx_after - tx_before)) $((frag_tx - frag_before)) $descriptions $((frag_after - frag_before)) \
  $((reasm_after - reasm_before)) $((fails_after - fails_before)) "${ip:-Ip4}"; then
  echo "the play ran from $play_began to $play_ended after the server started; the server's log:"
  cat "$dir/serve"
  exit 1
fi
