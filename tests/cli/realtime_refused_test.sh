#!/bin/sh
# `serve --realtime-priority` where the system refuses it (no CAP_SYS_NICE, RLIMIT_RTPRIO 0): one
# warning that says so, and the server runs and exits 0 as without it. Root runs it without
# CAP_SYS_NICE in its bounding set (still root, so the binary's path needs no other permissions).
# Usage: realtime_refused_test.sh ANIMERA
animera=$1
unprivileged=""
if [ "$(id -u)" = 0 ]; then unprivileged="setpriv --bounding-set=-sys_nice"; fi
out=$( (ulimit -r 0 2>/dev/null; $unprivileged "$animera" serve --realtime-priority 5 --duration 0.5 --quiet \
  --ingress 127.0.0.1:0 --subscribers 127.0.0.1:0) 2>&1 </dev/null)
status=$?
if [ "$status" != 0 ]; then
  echo "exit $status: $out"
  exit 1
fi
if ! echo "$out" | grep -q "real-time priority 5 refused"; then
  echo "no refusal warning: $out"
  exit 1
fi
echo "$out"
