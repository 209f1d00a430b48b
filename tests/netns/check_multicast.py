#!/usr/bin/env python3
# SPDX-License-Identifier: MIT
# Checks what two render nodes recorded from one multicast group (`animera dump --csv` of each), against
# the offline retarget of the same capture and against the server's interface counters; prints the
# figures and exits 1 naming the first check that fails.
# Usage: check_multicast.py NODE1.csv NODE2.csv OFFLINE.csv LATE.csv LATE_START_NS PLAYED SENT TX_PACKETS
# (PLAYED: frames the source sent; SENT: frames the server sent to the group, from its summary.)
import csv
import math
import sys

node1, node2, offline, late, late_start, played, frames, tx_packets = sys.argv[1:9]
late_start, played, frames, tx_packets = int(late_start), int(played), int(frames), int(tx_packets)


def frames_of(path):
    """sequence -> rows (every column but `frame` and arrival_ns), and sequence -> first arrival."""
    rows, arrival, names = {}, {}, {}
    with open(path) as f:
        for r in csv.DictReader(f):
            s = int(r["sequence"])
            rows.setdefault(s, []).append(tuple(v for k, v in r.items() if k not in ("frame", "arrival_ns")))
            arrival.setdefault(s, int(r["arrival_ns"]))
            names.setdefault(s, r["joint"])
    return rows, arrival, names


def angle(a, b):
    """Radians between two rotations (x, y, z, w), sign-agnostic: 2 atan2(|v|, |w|) of b^-1 a, which
    keeps its digits near 0 (acos of a dot product loses them: 1e-7 in the dot is 9e-4 rad)."""
    na, nb = math.sqrt(sum(x * x for x in a)), math.sqrt(sum(x * x for x in b))
    ax, ay, az, aw = (x / na for x in a)
    bx, by, bz, bw = (-b[0] / nb, -b[1] / nb, -b[2] / nb, b[3] / nb)
    x = bw * ax + bx * aw + by * az - bz * ay
    y = bw * ay - bx * az + by * aw + bz * ax
    z = bw * az + bx * ay - by * ax + bz * aw
    w = bw * aw - bx * ax - by * ay - bz * az
    return 2 * math.atan2(math.sqrt(x * x + y * y + z * z), abs(w))


def fail(message):
    print("FAIL: " + message)
    sys.exit(1)


print(f"server: {frames} of the {played} frames played sent to the group")
if frames < 0.9 * played:
    fail("the server sent under 90 % of the frames played")
a, _, names_a = frames_of(node1)
b, _, _ = frames_of(node2)
for name, got in (("node1", a), ("node2", b)):
    share = len(got) / frames
    print(f"{name}: {len(got)} of {frames} frames ({100 * share:.1f} %)")
    if share < 0.99:
        fail(f"{name} received under 99 % of the frames")
both = sorted(set(a) & set(b))
differ = [s for s in both if a[s] != b[s]]
print(f"frames both nodes received: {len(both)}, differing in any field: {len(differ)}")
if differ:
    fail(f"sequence {differ[0]} differs between the nodes")
if any(n.startswith("#") for n in names_a.values()):
    fail("node1 has frames no description named")

reference = {}
with open(offline) as f:
    for r in csv.DictReader(f):
        reference.setdefault(int(r["frame"]), []).append([float(r[k]) for k in ("qx", "qy", "qz", "qw")])
worst = 0.0
for s, rows in a.items():
    expected = reference.get(s - 1)  # the player's sequence counts frames from 1
    if expected is None or len(expected) != len(rows):
        fail(f"sequence {s}: no offline frame {s - 1} of {len(rows)} joints")
    for row, q in zip(rows, expected):
        worst = max(worst, angle([float(v) for v in row[1:5]], q))
print(f"largest angle from the offline retarget: {worst:.2e} rad")
if worst > 1e-4:
    fail("a joint differs from the offline retarget by more than 1e-4 rad")

_, late_arrival, late_names = frames_of(late)
named = [late_arrival[s] for s in late_arrival if not late_names[s].startswith("#")]
if not named:
    fail("the late joiner decoded no frame")
took = (min(named) - late_start) / 1e9
print(f"late joiner: first decoded frame {took:.3f} s after it started")
if took > 1.0:
    fail("the late joiner took over 1 s to decode a frame")

# One datagram per frame (and a description every 250 ms), not one per node.
print(f"server eth0 tx_packets during the run: {tx_packets} for {len(a)} frames to two nodes")
if tx_packets < frames or tx_packets > 1.1 * frames + 40:
    fail("the server sent other than one datagram per frame")
print("ok")
