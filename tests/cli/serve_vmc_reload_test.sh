#!/usr/bin/env bash
# SPDX-License-Identifier: MIT
# What the command line adds (`--vmc-out`) outlives a SIGHUP reload of the configuration file: after the
# reload, frames still reach the VMC receiver (`animera record --listen` standing in for one).
# Usage: serve_vmc_reload_test.sh ANIMERA_BINARY CAPTURE.bvh
set -euo pipefail
animera=$1
capture=$2
dir=$(mktemp -d)
trap 'kill "$serve" "$record" 2>/dev/null || true; rm -rf "$dir"' EXIT

wait_for() {  # file, text
  for _ in $(seq 100); do grep -q -- "$2" "$1" 2>/dev/null && return 0; sleep 0.05; done
  echo "timed out waiting for '$2' in $1:"; cat "$1"; return 1
}

"$animera" record --out "$dir/vmc.rec" --listen 127.0.0.1:0 > "$dir/record" &
record=$!
wait_for "$dir/record" "listening on"
port=$(sed -n 's/.*listening on 127.0.0.1:\([0-9]*\).*/\1/p' "$dir/record")

cat > "$dir/serve.conf" <<CONF
listen ingress 127.0.0.1:0
listen subscribers 127.0.0.1:0
CONF
"$animera" serve --config "$dir/serve.conf" --vmc-out "127.0.0.1:$port" --no-display > "$dir/out" 2> "$dir/err" &
serve=$!
wait_for "$dir/out" "kernel"
ingress=$(sed -n 's/^  ingress \(127\.0\.0\.1:[0-9]*\).*/\1/p' "$dir/out")

echo "stream_timeout_ms 800" >> "$dir/serve.conf"
kill -HUP "$serve"
wait_for "$dir/err" "reloaded $dir/serve.conf"

"$animera" play "$capture" --to "$ingress" --frames 20 --fps 200 --quiet
sleep 0.3
kill -INT "$record"
wait "$record"
cat "$dir/record"
grep -q "OSC datagrams, [1-9][0-9]* VMC frames" "$dir/record" || { echo "no VMC frames after the reload"; exit 1; }
kill -TERM "$serve"
wait "$serve"
echo "ok"
