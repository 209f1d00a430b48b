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
# bound of AlignedClock.TwoServersFedTheSameSourceEmitTheSamePoseInstantAtTheSameTick). A field frames gain later
# (a timecode) is one more entry.
SHARED_AT_A_TICK = {"pose_time_ns": 2_000_000}
WARM_UP_TICKS = 12  # 240 ms

# The hosts are namespaces of one machine: one CLOCK_MONOTONIC and one CLOCK_REALTIME, so the servers'
# send times map onto the wall clock's grid with one offset.
WALL_MINUS_MONOTONIC = time.clock_gettime_ns(time.CLOCK_REALTIME) - time.monotonic_ns()


def ticks_of(path):
    """grid instant -> the frame of that tick's first row, for the ticks whose pose lies between two source
    frames the server had (the two plays' frames are some milliseconds apart in phase, so where a server
    holds or continues past its newest frame the instants differ by that, aligned or not); and the frames'
    delays after their grid instant (ns). A send from a quarter period before a grid instant to three
    quarters after is that instant's: aligned frames leave microseconds after it, and a send so close to it
    must not fall either side by the microseconds of clock reading between here and the server. The first
    WARM_UP_TICKS are left out: each server's estimate of the source clock is made from the frames it has
    had, and here the two had different ones (two plays), so the first few estimates differ more."""
    _, first = checks.frames_of(path, (), key="frame")
    ticks, late = {}, []
    for _, row in sorted(first.items())[WARM_UP_TICKS:]:
        wall = int(row["server_send_time_ns"]) + WALL_MINUS_MONOTONIC + PERIOD_NS // 4
        late.append(wall % PERIOD_NS - PERIOD_NS // 4)
        if int(row["pose_time_ns"]) <= int(row["capture_time_ns"]):
            ticks[wall // PERIOD_NS] = row
    return ticks, late


def differences(a, b):
    """Field -> |a - b| for two frames of one tick, over the fields of SHARED_AT_A_TICK."""
    return {field: abs(int(a[field]) - int(b[field])) for field in SHARED_AT_A_TICK}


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
          ", ".join(f"{f} apart: median {statistics.median(d) / 1e3:.1f} us, at most {max(d) / 1e3:.1f} us"
                    for f, d in diffs.items() if d))
    if len(shared) < 50:
        fail(f"{name}: under 50 ticks (of 150 in the 3 s played) both servers sent a frame between source frames at")
    return diffs, medians


aligned1, aligned2, free1, free2 = sys.argv[1:5]
diffs, late = compare("aligned", aligned1, aligned2)
for field, d in diffs.items():
    if max(d) > SHARED_AT_A_TICK[field]:
        fail(f"aligned: {field} differs by {max(d)} ns at a tick, over {SHARED_AT_A_TICK[field]}")
if max(abs(x) for x in late) > 1_000_000:
    fail("aligned: a server's frames leave over 1 ms after the grid instant (median)")

# Without align each server ticks at its own phase (when its output went live) and samples the pose
# there: the instants at one grid period differ by the phases' distance, not by the estimates' error.
diffs, late = compare("not aligned", free1, free2)
apart = abs(late[0] - late[1])  # both frames of a tick are in its period: apart by the phases' difference
median_pose = statistics.median(diffs["pose_time_ns"])
print(f"not aligned: tick phases {apart / 1e3:.1f} us apart")
# Each phase falls anywhere in the period: both within 200 us of the grid by chance is 1 run in 2500.
if max(abs(x) for x in late) < 200_000:
    fail("not aligned: both servers' frames leave within 200 us of the grid, as if aligned")
if abs(median_pose - apart) > SHARED_AT_A_TICK["pose_time_ns"]:
    fail(f"not aligned: pose instants {median_pose} ns apart at a tick, not the phases' {apart} ns")
print("ok")
