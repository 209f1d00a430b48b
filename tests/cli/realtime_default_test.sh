#!/bin/sh
# `serve` raises its loop thread to real-time priority 10 by default where the process may (checked in
# /proc: one thread at SCHED_FIFO 10); where it may not, one note says so and the server runs and exits 0;
# `--normal-priority` makes no attempt and prints no note. Root runs the refused case without
# CAP_SYS_NICE in its bounding set. Usage: realtime_default_test.sh ANIMERA
animera=$1
serve() {
  exec "$animera" serve --duration 1 --quiet --ingress 127.0.0.1:0 --subscribers 127.0.0.1:0 "$@" </dev/null
}
# Field 40 of /proc/PID/task/TID/stat is rt_priority, 41 the policy (1: SCHED_FIFO). The command name
# (field 2) has no spaces here.
fifo_threads() {
  for stat in /proc/"$1"/task/*/stat; do awk '$41 == 1 && $40 == 10' "$stat"; done 2>/dev/null | wc -l
}

# Threads at SCHED_FIFO 10 half a second into a one-second serve with the arguments given.
fifo_threads_of_serve() {
  serve "$@" >/dev/null 2>&1 &
  pid=$!
  sleep 0.5
  count=$(fifo_threads $pid)
  wait $pid || { echo "serve $* failed" >&2; return 1; }
  echo "$count"
}

if chrt -f 10 true 2>/dev/null; then
  raised=$(fifo_threads_of_serve) || exit 1
  if [ "$raised" != 1 ]; then
    echo "by default with the right to raise it: $raised threads at SCHED_FIFO 10, expected 1"
    exit 1
  fi
  raised=$(fifo_threads_of_serve --normal-priority) || exit 1
  if [ "$raised" != 0 ]; then
    echo "--normal-priority: $raised threads at SCHED_FIFO 10, expected none"
    exit 1
  fi
fi

unprivileged=""
if [ "$(id -u)" = 0 ]; then unprivileged="setpriv --bounding-set=-sys_nice"; fi
out=$( (ulimit -r 0 2>/dev/null; ulimit -e 0 2>/dev/null; $unprivileged "$animera" serve --duration 0.5 --quiet \
  --ingress 127.0.0.1:0 --subscribers 127.0.0.1:0) 2>&1 </dev/null) || { echo "refused: serve failed: $out"; exit 1; }
if [ "$(echo "$out" | grep -c "note: the loop runs at normal priority")" != 1 ]; then
  echo "refused: no one-line note: $out"
  exit 1
fi
out=$( (ulimit -r 0 2>/dev/null; ulimit -e 0 2>/dev/null; $unprivileged "$animera" serve --normal-priority --duration 0.5 \
  --quiet --ingress 127.0.0.1:0 --subscribers 127.0.0.1:0) 2>&1 </dev/null) || { echo "--normal-priority failed: $out"; exit 1; }
if echo "$out" | grep -q "priority"; then
  echo "--normal-priority: said something about priority: $out"
  exit 1
fi
echo "ok"
