#!/usr/bin/env bash
# SPDX-License-Identifier: MIT
# `animera serve` as a process: SIGHUP reloads the configuration, a bad one keeps the running one and says
# why, SIGTERM stops it cleanly with the summary. Usage: serve_signals_test.sh ANIMERA_BINARY
set -euo pipefail
animera=$1
dir=$(mktemp -d)
trap 'kill "$pid" 2>/dev/null || true; rm -rf "$dir"' EXIT

cat > "$dir/serve.conf" <<CONF
listen ingress 127.0.0.1:0
listen subscribers 127.0.0.1:0
stream_timeout_ms 500
CONF
"$animera" serve --config "$dir/serve.conf" --no-display > "$dir/out" 2> "$dir/err" &
pid=$!

wait_for() {  # file, text
  for _ in $(seq 100); do grep -q -- "$2" "$1" && return 0; sleep 0.05; done
  echo "timed out waiting for '$2' in $1:"; cat "$1"; return 1
}
wait_for "$dir/out" "kernel"

echo "stream_timeout_ms lots" >> "$dir/serve.conf"
kill -HUP "$pid"
wait_for "$dir/err" "reload failed, keeping the running configuration"
grep -q "serve.conf:4: expected a whole number" "$dir/err" || { echo "the message must name the file and line:"; cat "$dir/err"; exit 1; }

sed -i '$d' "$dir/serve.conf"
echo "stream_timeout_ms 800" >> "$dir/serve.conf"
kill -HUP "$pid"
wait_for "$dir/err" "reloaded $dir/serve.conf"

kill -TERM "$pid"
wait "$pid"
status=$?
[ "$status" -eq 0 ] || { echo "exit status $status after SIGTERM"; exit 1; }
wait_for "$dir/out" "summary:"

# Two quick Ctrl-Cs: the second must not kill the server before its summary.
for _ in 1 2 3; do
  "$animera" serve --config "$dir/serve.conf" --no-display > "$dir/out2" 2>&1 &
  pid=$!
  wait_for "$dir/out2" "kernel"
  kill -INT "$pid"
  kill -INT "$pid" 2>/dev/null || true  # it may have exited already
  status=0
  wait "$pid" || status=$?
  [ "$status" -eq 0 ] || { echo "exit status $status after two SIGINTs"; cat "$dir/out2"; exit 1; }
  grep -q "summary:" "$dir/out2" || { echo "no summary after two SIGINTs"; cat "$dir/out2"; exit 1; }
done
echo "ok"
