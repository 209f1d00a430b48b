#!/usr/bin/env python3
# SPDX-License-Identifier: MIT
# Checks what two render nodes took from one DDS topic (`animera dds-listen --csv` on each) against the
# offline retarget of the same capture; prints the figures and exits 1 naming the first check that fails.
# Usage: check_dds.py NODE1.csv NODE2.csv OFFLINE.csv PLAYED WRITTEN
# (PLAYED: frames the source sent; WRITTEN: samples the server wrote, from its summary.)
import os
import sys

sys.dont_write_bytecode = True  # no __pycache__ in the source tree
sys.path.insert(0, os.path.dirname(__file__))
import checks  # noqa: E402
from checks import fail  # noqa: E402

node1, node2, offline, played, written = sys.argv[1:6]
played, written = int(played), int(written)

print(f"server: {written} samples written for the {played} frames played")
# How many frames the publisher keeps up with is the machine's speed, not the path's correctness (a
# sanitizer build on a loaded machine wrote 504 of 600; a full ring drops, never blocks the frame loop):
# this asks only that most frames went out, and the nodes below that they took all that did.
if written < 0.5 * played:
    fail("the server wrote under half of the frames played")
# Every field but the reader's own: its sample count and its arrival time.
a, _ = checks.frames_of(node1, ("sample", "arrival_ns"))
b, _ = checks.frames_of(node2, ("sample", "arrival_ns"))
for name, got in (("node1", a), ("node2", b)):
    share = len(got) / written
    print(f"{name}: {len(got)} of {written} samples ({100 * share:.1f} %)")
    # Which ones a node lacks tells discovery (the first few) from loss on the way (scattered).
    other = b if name == "node1" else a
    lacking = sorted(set(other) - set(got))
    if got:
        print(f"{name}: sequences {min(got)} to {max(got)}; lacking the other node's {lacking[:20]}")
    if share < 0.99:
        fail(f"{name} received under 99 % of the samples")
    if any(len(rows) != len(next(iter(got.values()))) for rows in got.values()):
        fail(f"{name} took a sequence twice or samples of different sizes")
both = sorted(set(a) & set(b))
differ = [s for s in both if a[s] != b[s]]
print(f"samples both nodes received: {len(both)}, differing in any field: {len(differ)}")
if differ:
    fail(f"sequence {differ[0]} differs between the nodes")

worst = checks.worst_against_offline({s: [[float(v) for v in row[1:5]] for row in rows] for s, rows in a.items()}, offline)
print(f"largest angle from the offline retarget: {worst:.2e} rad")
if worst > 1e-4:
    fail("a joint differs from the offline retarget by more than 1e-4 rad")
print("ok")
