#!/usr/bin/env bash
# SPDX-License-Identifier: MIT
# --quiet as docs/tools.md promises it, against a live server on loopback: `animera record --subscribe`
# records the frames and prints nothing (no `record: subscribed` line, no summary), and `animera
# dds-listen` prints the samples and nothing on stderr (no `found ... writer(s)` line, no summary).
# Beside each runs the same command without --quiet, which must print those lines: the quiet one would
# have had them to print. Cyclone DDS stays on loopback (bench/cyclonedds_loopback.xml).
# Usage: quiet_test.sh ANIMERA_BINARY CAPTURE.bvh SOURCE_DIR
set -euo pipefail
animera=$1
capture=$2
source_dir=$3
dir=$(mktemp -d)
pids=()
trap 'kill "${pids[@]}" 2>/dev/null || true; rm -rf "$dir"' EXIT
export CYCLONEDDS_URI="file://$source_dir/bench/cyclonedds_loopback.xml"

wait_for() {  # file, text
  for _ in $(seq 200); do grep -q -- "$2" "$1" 2>/dev/null && return 0; sleep 0.05; done
  echo "timed out waiting for '$2' in $1:"; cat "$1"; return 1
}
expect() {  # file, pattern, what
  grep -Eq -- "$2" "$1" || { echo "expected $3 ($2) in $1:"; cat "$1"; exit 1; }
}
expect_empty() {  # file, what
  [ ! -s "$1" ] || { echo "expected nothing from $2, got:"; cat "$1"; exit 1; }
}

"$animera" serve --ingress 127.0.0.1:0 --subscribers 127.0.0.1:0 --no-display --duration 30 \
  --destination "dds topic quiet_test stream capture character humanik" > "$dir/serve" 2>&1 &
pids+=($!)
wait_for "$dir/serve" "kernel"
ingress=$(sed -n 's/^  ingress \(127\.0\.0\.1:[0-9]*\).*/\1/p' "$dir/serve")
subscribers=$(sed -n 's/^  subscribers \(127\.0\.0\.1:[0-9]*\).*/\1/p' "$dir/serve")

for quiet in loud quiet; do
  flag=""; [ "$quiet" = quiet ] && flag=--quiet
  "$animera" dds-listen --topic quiet_test --duration 30 $flag > "$dir/dds_$quiet.out" 2> "$dir/dds_$quiet.err" &
  pids+=($!)
  "$animera" record --out "$dir/$quiet.rec" --subscribe "$subscribers" --stream capture --character humanik \
    --duration 30 $flag > "$dir/record_$quiet.out" 2> "$dir/record_$quiet.err" &
  pids+=($!)
done
# The loud ones say when they are ready; the quiet ones, started with them, are given as long again.
wait_for "$dir/dds_loud.err" "found 1 writer"
wait_for "$dir/record_loud.out" "record: subscribed"
sleep 1
"$animera" play "$capture" --to "$ingress" --stream capture --frames 240 --fps 120 --quiet
sleep 0.5
kill -TERM "${pids[@]:1}"  # the listeners and recorders end on SIGTERM, and write their summaries
wait "${pids[@]:1}" || true
kill -TERM "${pids[0]}"
wait "${pids[0]}" || true

expect "$dir/dds_loud.err" "found 1 writer" "dds-listen's writer line without --quiet"
expect "$dir/record_loud.out" "record: subscribed" "record's subscription line without --quiet"
expect_empty "$dir/dds_quiet.err" "dds-listen --quiet on stderr"
expect_empty "$dir/record_quiet.out" "record --quiet on stdout"
expect_empty "$dir/record_quiet.err" "record --quiet on stderr"
# And both quiet ones did their work: samples listed, frames recorded.
samples=$(grep -c . "$dir/dds_quiet.out" || true)
frames=$("$animera" dump "$dir/quiet.rec" | awk '$4 == "TargetFrame" { n++ } END { print n + 0 }')
echo "dds-listen --quiet: $samples lines; record --quiet: $frames frames"
[ "$samples" -gt 0 ] || { echo "dds-listen --quiet listed no sample"; exit 1; }
[ "$frames" -gt 0 ] || { echo "record --quiet recorded no frame:"; "$animera" dump "$dir/quiet.rec" | sed -n 1,8p; exit 1; }
echo PASS
