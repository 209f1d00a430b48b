#!/usr/bin/env bash
# SPDX-License-Identifier: MIT
# A shared key as a studio uses it: `animera keygen`, a server with `key FILE` in its configuration, and
# play, record and replay given --key. Keyed clients are served; a player and a recorder without the key
# get nothing and are counted (`unauthenticated`); a keyed replay reaches a keyed recorder.
# Usage: shared_key_test.sh ANIMERA_BINARY CAPTURE.bvh
set -euo pipefail
animera=$1
capture=$2
dir=$(mktemp -d)
trap 'kill "$serve" 2>/dev/null || true; rm -rf "$dir"' EXIT

wait_for() {  # file, text
  for _ in $(seq 100); do grep -q -- "$2" "$1" 2>/dev/null && return 0; sleep 0.05; done
  echo "timed out waiting for '$2' in $1:"; cat "$1"; return 1
}
expect() {  # file, pattern, what
  grep -Eq -- "$2" "$1" || { echo "expected $3 ($2) in $1:"; cat "$1"; exit 1; }
}

"$animera" keygen "$dir/studio.key" > /dev/null
if "$animera" keygen "$dir/studio.key" 2> "$dir/again"; then echo "keygen overwrote a key"; exit 1; fi
expect "$dir/again" "studio.key: cannot create the key file: File exists" "a refusal naming the file"

cat > "$dir/serve.conf" <<CONF
listen ingress 127.0.0.1:0
listen subscribers 127.0.0.1:0
key studio.key
CONF
"$animera" serve --config "$dir/serve.conf" --no-display > "$dir/out" 2> "$dir/err" &
serve=$!
wait_for "$dir/out" "kernel"
ingress=$(sed -n 's/^  ingress \(127\.0\.0\.1:[0-9]*\).*/\1/p' "$dir/out")
subscribers=$(sed -n 's/^  subscribers \(127\.0\.0\.1:[0-9]*\).*/\1/p' "$dir/out")

"$animera" play "$capture" --to "$ingress" --stream keyed --key "$dir/studio.key" --frames 1000 --fps 200 --quiet &
player=$!
"$animera" play "$capture" --to "$ingress" --stream stranger --frames 50 --fps 200 --quiet
"$animera" record --out "$dir/keyed.rec" --subscribe "$subscribers" --stream keyed --character humanik \
  --key "$dir/studio.key" --duration 1.5 > "$dir/keyed"
"$animera" record --out "$dir/stranger.rec" --subscribe "$subscribers" --stream keyed --character humanik \
  --duration 1 > "$dir/stranger"
wait "$player"
expect "$dir/keyed" "recorded [0-9]+ records .*: [1-9][0-9]+ frames, 1 acks" "frames for the keyed recorder"
expect "$dir/stranger" "recorded 0 records .*: 0 frames, 0 acks" "nothing for the recorder without the key"

# The keyed subscription's recording, replayed with the key to a keyed recorder, arrives whole; a
# recorder with another key records none of it.
"$animera" keygen "$dir/other.key" > /dev/null
for key in studio other; do
  "$animera" record --out "$dir/replayed_$key.rec" --listen 127.0.0.1:0 --key "$dir/$key.key" > "$dir/replayed_$key" &
  recorder=$!
  wait_for "$dir/replayed_$key" "listening on"
  port=$(sed -n 's/.*listening on 127.0.0.1:\([0-9]*\).*/\1/p' "$dir/replayed_$key")
  "$animera" replay "$dir/keyed.rec" --to "127.0.0.1:$port" --speed 4 --key "$dir/studio.key" --quiet
  sleep 0.3
  kill -INT "$recorder"
  wait "$recorder"
done
recorded=$(sed -n 's/.*recorded \([0-9]*\) records.*/\1/p' "$dir/keyed")
expect "$dir/replayed_studio" "recorded $recorded records" "every replayed record"
expect "$dir/replayed_other" "recorded 0 records.*; $recorded datagrams without a good tag of the key, not recorded" \
  "every replayed datagram refused under another key"

kill -INT "$serve"
wait "$serve"
expect "$dir/out" "^  unauthenticated +[1-9][0-9]* " "the unkeyed player's and recorder's datagrams counted"
expect "$dir/out" "stream keyed: 1000 frames" "the keyed stream"
if grep -q "stream stranger" "$dir/out"; then echo "the unkeyed player made a stream"; cat "$dir/out"; exit 1; fi

# With a key, a native port beyond loopback is not open to anyone: no warning for it.
"$animera" serve --ingress 0.0.0.0:0 --subscribers 127.0.0.1:0 --key "$dir/studio.key" --duration 0.2 --no-display --quiet \
  2> "$dir/warn"
if grep -q "reachable beyond" "$dir/warn"; then echo "warned although a key is set:"; cat "$dir/warn"; exit 1; fi
echo "ok"
