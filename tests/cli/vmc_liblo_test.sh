#!/usr/bin/env bash
# SPDX-License-Identifier: MIT
# VMC against liblo, an OSC implementation we did not write (Debian's python3-liblo), with the real
# commands a user runs:
#   1. `animera serve --vmc-out` fed by `animera play`: a liblo receiver (tests/vmc/liblo_marionette.py,
#      standing in for EVMC4U) sees bundles of at most 1200 bytes, one Apply per frame, and bone poses
#      equal to the offline retarget onto the unity character.
#   2. The same frames, encoded again by liblo (tests/vmc/liblo_performer.py), into `animera serve`'s VMC
#      listener, retargeted for a HumanIK subscriber (`animera record --subscribe`): equal to retargeting
#      the capture onto HumanIK directly, within 1e-4 rad.
# Usage: vmc_liblo_test.sh ANIMERA_BINARY CAPTURE.bvh TESTS_DIR
set -euo pipefail
animera=$1
capture=$2
tests=$3
python=/usr/bin/python3
frames=120
dir=$(mktemp -d)
pids=()
trap 'kill "${pids[@]}" 2>/dev/null || true; rm -rf "$dir"' EXIT
[ -x "$python" ] || { echo "$python is missing: the cross-check needs Debian's python3 and python3-liblo"; exit 1; }

wait_for() {  # file, text
  for _ in $(seq 200); do grep -q -- "$2" "$1" 2>/dev/null && return 0; sleep 0.05; done
  echo "timed out waiting for '$2' in $1:"; cat "$1"; return 1
}

# 1. VMC out to liblo.
"$python" -u "$tests/vmc/liblo_marionette.py" 20 "$frames" > "$dir/received" &
marionette=$!
pids+=($marionette)
wait_for "$dir/received" '"port"'
port=$(head -1 "$dir/received" | sed 's/[^0-9]//g')
"$animera" serve --vmc-out "127.0.0.1:$port" --ingress 127.0.0.1:0 --subscribers 127.0.0.1:0 --no-display > "$dir/serve1" &
pids+=($!)
wait_for "$dir/serve1" "kernel"
ingress=$(sed -n 's/^  ingress \(127\.0\.0\.1:[0-9]*\).*/\1/p' "$dir/serve1")
"$animera" play "$capture" --to "$ingress" --frames "$frames" --fps 120 --quiet
wait "$marionette"
tail -1 "$dir/received"
"$animera" retarget --source "$capture" --target unity --out "$dir/unity.csv" --quiet
# The server may miss a frame or two while it builds the retarget (sanitizer builds are slow): the
# check says which frames arrived, and the second half follows them.
"$python" "$tests/vmc/check_vmc.py" received "$dir/received" "$dir/unity.csv" "$dir/matches"

# 2. liblo's VMC in, retargeted onto HumanIK.
cat > "$dir/serve.conf" <<CONF
listen ingress 127.0.0.1:0
listen subscribers 127.0.0.1:0
listen vmc 127.0.0.1:0 stream performer
CONF
"$animera" serve --config "$dir/serve.conf" --no-display > "$dir/serve2" &
pids+=($!)
wait_for "$dir/serve2" "kernel"
subscribers=$(sed -n 's/^  subscribers \(127\.0\.0\.1:[0-9]*\).*/\1/p' "$dir/serve2")
vmc=$(sed -n 's/^  vmc 127\.0\.0\.1:\([0-9]*\).*/\1/p' "$dir/serve2")
"$animera" record --out "$dir/humanik.rec" --subscribe "$subscribers" --stream performer --character humanik > "$dir/record" &
record=$!
pids+=($record)
wait_for "$dir/record" "record: subscribed"  # acknowledged (pending) before the performer starts
"$python" -u "$tests/vmc/liblo_performer.py" "$dir/received" "$vmc" 0.01
sleep 0.3
kill -INT "$record"
wait "$record"
cat "$dir/record"
"$animera" dump "$dir/humanik.rec" --csv > "$dir/humanik_live.csv"
"$animera" retarget --source "$capture" --target humanik --out "$dir/humanik.csv" --quiet
"$python" "$tests/vmc/check_vmc.py" retargeted "$dir/humanik_live.csv" "$dir/humanik.csv" "$dir/matches" 1e-4 $((frames / 2))
echo "ok"
