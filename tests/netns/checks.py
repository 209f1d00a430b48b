# SPDX-License-Identifier: MIT
# What the namespace tests' checkers share: frames read from CSV by sequence, the offline retarget to
# compare them with, and the sign-agnostic angle between two rotations.
import csv
import math
import sys


def fail(message):
    print("FAIL: " + message)
    sys.exit(1)


def frames_of(path, ignored, key="sequence"):
    """key -> rows (every column but those in `ignored`), and key -> the first row as a dict: by sequence,
    or by `frame` (dump's count of frames) where frames may repeat a sequence (a clock's)."""
    rows, first = {}, {}
    with open(path) as f:
        for r in csv.DictReader(f):
            s = int(r[key])
            rows.setdefault(s, []).append(tuple(v for k, v in r.items() if k not in ignored))
            first.setdefault(s, r)
    return rows, first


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


def worst_against_offline(rotations, offline):
    """The largest angle between the frames received (sequence -> [(qx, qy, qz, qw)] in joint order) and
    `animera retarget`'s CSV of the same capture; fails naming a sequence it has no frame for."""
    reference = {}
    with open(offline) as f:
        for r in csv.DictReader(f):
            reference.setdefault(int(r["frame"]), []).append([float(r[k]) for k in ("qx", "qy", "qz", "qw")])
    worst = 0.0
    for s, joints in rotations.items():
        expected = reference.get(s - 1)  # the player's sequence counts frames from 1
        if expected is None or len(expected) != len(joints):
            fail(f"sequence {s}: no offline frame {s - 1} of {len(joints)} joints")
        for q, e in zip(joints, expected):
            worst = max(worst, angle(q, e))
    return worst
