#!/usr/bin/env python3
# SPDX-License-Identifier: MIT
# Checks the frames a render node recorded from two servers' clock outputs (`animera dump --csv` of
# each), aligned and not: prints the figures and exits 1 naming the first check that fails.
# Usage: check_aligned.py SERVER1_ALIGNED.csv SERVER2_ALIGNED.csv SERVER1_FREE.csv SERVER2_FREE.csv
import os
import statistics
import sys
import time

sys.dont_write_bytecode = True  # no __pycache__ in the source tree
sys.path.insert(0, os.path.dirname(__file__))
import checks  # noqa: E402
from checks import fail  # noqa: E402

PERIOD_NS = 20_000_000  # clock 50
# What two servers' frames of one tick must share, each with how far apart they may be (ns): the pose
# instant, up to the two servers' estimates of the source clock, each made from the frames it had (the
# bound of AlignedClock.TwoServersFedTheSameSourceEmitTheSamePoseInstantAtTheSameTick), and the SMPTE
# timecode, which is the tick's grid instant's: equal (a label is compared as equal or not, 0 or 1).
SHARED_AT_A_TICK = {"pose_time_ns": 2_000_000, "timecode": 0}
WARM_UP_TICKS = 10  # 200 ms
# A server's two outputs estimate the source clock from the same frames at the same receive times, so
# their pose instants differ by the instants sampled, within this (ns).
SAME_SERVER_NS = 200_000

# The hosts are namespaces of one machine: one CLOCK_MONOTONIC and one CLOCK_REALTIME, so the servers'
# send times map onto the wall clock's grid with one offset.
WALL_MINUS_MONOTONIC = time.clock_gettime_ns(time.CLOCK_REALTIME) - time.monotonic_ns()


def ticks_of(path):
    """grid instant -> the first row of the frame sent at it, and the frames' delays after their grid
    instant (ns). A send from a quarter period before a grid instant to three quarters after is that
    instant's: aligned frames leave microseconds after it, and a send so close to it must not fall either
    side by the microseconds of clock reading between here and the server. An output's first
    WARM_UP_TICKS are left out: its timeline then holds a frame or two, and each server's estimate of
    the source clock is made from the few it has."""
    _, first = checks.frames_of(path, (), key="frame")
    ticks, late = {}, []
    for _, row in sorted(first.items())[WARM_UP_TICKS:]:
        wall = int(row["server_send_time_ns"]) + WALL_MINUS_MONOTONIC + PERIOD_NS // 4
        late.append(wall % PERIOD_NS - PERIOD_NS // 4)
        ticks[wall // PERIOD_NS] = row
    return ticks, late


def differences(a, b):
    """Field -> |a - b| for two frames of one tick, over the fields of SHARED_AT_A_TICK."""
    def apart(field):
        if field == "timecode":
            if not a[field]:
                fail("a frame carries no timecode")
            return int(a[field] != b[field])
        return abs(int(a[field]) - int(b[field]))
    return {field: apart(field) for field in SHARED_AT_A_TICK}


def compare(name, path1, path2):
    """Each field's differences over the ticks both servers sent a frame at, and the two servers' median
    delays after the grid (ns)."""
    a, late_a = ticks_of(path1)
    b, late_b = ticks_of(path2)
    shared = sorted(set(a) & set(b))
    diffs = {field: [differences(a[t], b[t])[field] for t in shared] for field in SHARED_AT_A_TICK}
    medians = (statistics.median(late_a), statistics.median(late_b)) if late_a and late_b else (0, 0)
    print(f"{name}: {len(a)} and {len(b)} frames, {len(shared)} ticks shared; after the grid (median) "
          f"{medians[0] / 1e3:.1f} / {medians[1] / 1e3:.1f} us; " +
          ", ".join(f"{f} differs at {sum(d)} of {len(d)} ticks" if f == "timecode" else
                    f"{f} apart: median {statistics.median(d) / 1e3:.1f} us, at most {max(d) / 1e3:.1f} us"
                    for f, d in diffs.items() if d))
    if len(shared) < 50:
        fail(f"{name}: under 50 ticks (of 150 in the 3 s played) both servers sent a frame at")
    return diffs, medians


aligned1, aligned2, free1, free2 = sys.argv[1:5]
diffs, late = compare("aligned", aligned1, aligned2)
for field, d in diffs.items():
    if max(d) > SHARED_AT_A_TICK[field]:
        fail(f"aligned: {field} differs by {max(d)} at a tick, over {SHARED_AT_A_TICK[field]}")
if max(abs(x) for x in late) > 1_000_000:
    fail("aligned: a server's frames leave over 1 ms after the grid instant (median)")

# Without align each server ticks at its own phase, set by when its output started, and samples the pose
# there rather than at the grid instant: its frame of a period carries the aligned frame's pose instant
# plus that phase, and the two servers' frames differ by their phases' difference. How close the two
# phases fall is chance (one source starts both outputs at nearly the same moment), so that difference is
# reported and checked against the phases, not required to be large.
bound = SHARED_AT_A_TICK["pose_time_ns"]
phases = []
for n, (aligned, free) in enumerate(((aligned1, free1), (aligned2, free2)), 1):
    on_grid, _ = ticks_of(aligned)
    own, late = ticks_of(free)
    phase = statistics.median(late)
    after = statistics.median(int(own[t]["pose_time_ns"]) - int(on_grid[t]["pose_time_ns"]) for t in set(own) & set(on_grid))
    print(f"server{n} not aligned: ticks {phase / 1e3:.1f} us after the grid (median), pose instants {after / 1e3:.1f} us "
          "after the aligned output's")
    if abs(after - phase) > SAME_SERVER_NS:
        fail(f"server{n} not aligned: the pose instant is not the one at its own tick")
    phases.append(phase)
# Aligned frames leave a few microseconds after the grid; an unaligned phase within 20 us of it on both
# servers by chance is 1 run in 500.
if max(abs(p) for p in phases) < 20_000:
    fail("not aligned: both servers' frames leave within 20 us of the grid, as if aligned")
diffs, _ = compare("not aligned", free1, free2)
apart = abs(phases[0] - phases[1])  # both frames of a tick are in its period: apart by the phases' difference
median_pose = statistics.median(diffs["pose_time_ns"])
print(f"not aligned: tick phases {apart / 1e3:.1f} us apart")
if abs(median_pose - apart) > bound:
    fail(f"not aligned: pose instants {median_pose} ns apart at a tick, not the phases' {apart} ns")
print("ok")
