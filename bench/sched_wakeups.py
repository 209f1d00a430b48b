#!/usr/bin/env python3
# SPDX-License-Identifier: MIT
# How long the real-time loop threads waited to run after being woken, and what held their CPU, from a
# system-wide scheduler trace:
#   perf record -e sched:sched_waking -e sched:sched_wakeup -e sched:sched_switch -a -o sched.perf -- COMMAND
#   perf script -i sched.perf -F comm,tid,cpu,time,event,trace | bench/sched_wakeups.py [PRIO]
# PRIO: the kernel priority of the threads to follow (89, the default, is SCHED_FIFO 10, `serve`'s loop).
import collections
import re
import sys

prio = sys.argv[1] if len(sys.argv) > 1 else "89"
line_re = re.compile(r"\s*(\S.*?)\s+(\d+)\s+\[(\d+)\]\s+([\d.]+):\s+sched:(\w+):\s+(.*)")
waking_re = re.compile(r"pid=(\d+) prio=(\d+)")
switch_re = re.compile(r"prev_comm=(.*) prev_pid=\d+ prev_prio=(\d+) .* ==> next_comm=.* next_pid=(\d+) next_prio=(\d+)")
woken = {}   # tid -> when it was woken
delays = []  # (us, the task it took the CPU from, that task's priority)
for line in sys.stdin:
    m = line_re.match(line)
    if not m:
        continue
    event, rest, t = m.group(5), m.group(6), float(m.group(4))
    if event == "sched_waking":
        w = waking_re.search(rest)
        if w and w.group(2) == prio:
            woken.setdefault(w.group(1), t)
    elif event == "sched_switch":
        s = switch_re.search(rest)
        if s and s.group(4) == prio and s.group(3) in woken:
            delays.append(((t - woken.pop(s.group(3))) * 1e6, s.group(1), s.group(2)))
if not delays:
    sys.exit(f"no wake-ups of threads at priority {prio} in the trace")
us = sorted(d[0] for d in delays)
print(f"{len(us)} wake-ups at priority {prio}: wake to run p50 {us[len(us) // 2]:.1f} us, "
      f"p99 {us[int(len(us) * 0.99)]:.1f} us, max {us[-1]:.1f} us")
late = [d for d in delays if d[0] > 100]
print(f"over 100 us: {len(late)}; the CPU was held by:")
for (comm, p), n in collections.Counter((re.sub(r"[-/:]?\d+$", "", c), p) for _, c, p in late).most_common():
    print(f"  {comm} (priority {p}): {n}")
for d in sorted(late, reverse=True)[:10]:
    print(f"  {d[0]:8.1f} us, until {d[1]} (priority {d[2]}) switched away")
