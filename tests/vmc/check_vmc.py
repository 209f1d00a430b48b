# SPDX-License-Identifier: MIT
#
# Checks for tests/cli/vmc_liblo_test.sh, on what liblo decoded (liblo_marionette.py's lines) and on
# CSV files (`animera retarget`, `animera dump --csv`). Plain Python 3; exits 1 saying what is wrong.
#
#   check_vmc.py received MARIONETTE_OUTPUT REFERENCE_CSV MATCHES_OUT
#       Every datagram a bundle of at most 1200 bytes; every frame Root/Pos first, then one Bone/Pos
#       ("sfffffff") per character joint in the reference's joint order, then /VMC/Ext/OK 1,
#       /VMC/Ext/T and one /VMC/Ext/Blend/Apply last; each frame's bones equal (to float32) a frame of
#       the offline retarget REFERENCE_CSV, the frames in order. Writes which reference frame each
#       received frame is to MATCHES_OUT (one index per line).
#   check_vmc.py retargeted DUMP_CSV REFERENCE_CSV MATCHES RADIANS MIN_FRAMES
#       Each recorded TargetFrame (dump --csv) equals the reference frame its sequence names: sequence
#       n is the n-th frame sent on, which MATCHES (from `received`) maps to a reference frame; every
#       joint within RADIANS, sign-agnostically; at least MIN_FRAMES frames.
import csv
import json
import math
import sys


def fail(message):
    print("check_vmc: " + message)
    sys.exit(1)


def angle(a, b):
    """Radians between two rotations given as x, y, z, w, sign-agnostic: 2 atan2(|v|, |w|) of a^-1 b,
    which keeps its digits near 0 (acos of a dot product does not)."""
    na, nb = math.sqrt(sum(x * x for x in a)), math.sqrt(sum(x * x for x in b))
    ax, ay, az, aw = (x / na for x in a)
    bx, by, bz, bw = (x / nb for x in b)
    # conj(a) * b
    w = aw * bw + ax * bx + ay * by + az * bz
    x = aw * bx - ax * bw - ay * bz + az * by
    y = aw * by + ax * bz - ay * bw - az * bx
    z = aw * bz - ax * by + ay * bx - az * bw
    return 2 * math.atan2(math.sqrt(x * x + y * y + z * z), abs(w))


def reference(path):
    frames, joints = [], []
    with open(path) as f:
        for row in csv.DictReader(f):
            i = int(row["frame"])
            if i == len(frames):
                frames.append([])
            if i == 0:
                joints.append(row["joint"])
            frames[i].append([float(row[k]) for k in ("px", "py", "pz", "qx", "qy", "qz", "qw")])
    return joints, frames


def received(marionette, reference_csv, matches_out):
    joints, ref = reference(reference_csv)
    frames, current = [], []
    for line in open(marionette):
        d = json.loads(line)
        if "error" in d:
            fail("the marionette: " + d["error"])
        if "messages" not in d:
            continue
        if not d["bundle"] or d["size"] > 1200:
            fail("a datagram of %d bytes, bundle %s: VMC sends bundles of at most 1200" % (d["size"], d["bundle"]))
        current += d["messages"]
        if d["messages"] and d["messages"][-1][0] == "/VMC/Ext/Blend/Apply":
            frames.append(current)
            current = []
    if not frames:
        fail("no frame received")
    addresses = ["/VMC/Ext/Root/Pos"] + ["/VMC/Ext/Bone/Pos"] * len(joints) + ["/VMC/Ext/OK", "/VMC/Ext/T", "/VMC/Ext/Blend/Apply"]
    matched, matches = -1, []
    for n, frame in enumerate(frames):
        if [m[0] for m in frame] != addresses:
            fail("frame %d: messages %s" % (n, [m[0] for m in frame][:5]))
        types = [m[1] for m in frame]
        if types[:-3] != ["sfffffff"] * (len(joints) + 1) or types[-3:] != ["i", "f", ""]:
            fail("frame %d: type tags %s" % (n, types))
        if frame[0][2][0] != "root" or frame[-3][2] != [1]:
            fail("frame %d: root %s, OK %s" % (n, frame[0][2][0], frame[-3][2]))
        bones = frame[1:1 + len(joints)]
        if [b[2][0] for b in bones] != joints:
            fail("frame %d: bone names differ from the character's joints" % n)
        values = [[float(v) for v in b[2][1:]] for b in bones]
        # The frames come in order; find this one among the next reference frames (UDP may lose some).
        for k in range(matched + 1, min(len(ref), matched + 20)):
            if all(abs(a - b) <= 1e-6 * max(1.0, abs(b)) for got, want in zip(values, ref[k]) for a, b in zip(got, want)):
                matched = k
                matches.append(k)
                break
        else:
            fail("frame %d matches no reference frame after %d" % (n, matched))
    with open(matches_out, "w") as out:
        out.write("".join("%d\n" % k for k in matches))
    print("check_vmc: %d frames, %d bones each, equal to the offline retarget (reference frames %d to %d)"
          % (len(frames), len(joints), matches[0], matched))


def retargeted(dump_csv, reference_csv, matches_file, radians, min_frames):
    joints, ref = reference(reference_csv)
    matches = [int(line) for line in open(matches_file)]
    worst, frames = 0.0, {}
    with open(dump_csv) as f:
        for row in csv.DictReader(f):
            frames.setdefault(int(row["sequence"]), []).append(row)
    for sequence, rows in frames.items():
        if [r["joint"] for r in rows] != joints:
            fail("sequence %d: joints differ from the reference" % sequence)
        want = ref[matches[sequence - 1]]
        for r, w in zip(rows, want):
            worst = max(worst, angle([float(r[k]) for k in ("qx", "qy", "qz", "qw")], w[3:]))
    if len(frames) < min_frames:
        fail("only %d frames recorded (want %d)" % (len(frames), min_frames))
    if worst > radians:
        fail("a joint %.3g radians from the direct retarget (allowed %.3g)" % (worst, radians))
    print("check_vmc: %d frames, worst joint %.3g radians from the direct retarget" % (len(frames), worst))


if sys.argv[1] == "received":
    received(sys.argv[2], sys.argv[3], sys.argv[4])
elif sys.argv[1] == "retargeted":
    retargeted(sys.argv[2], sys.argv[3], sys.argv[4], float(sys.argv[5]), int(sys.argv[6]))
else:
    fail("unknown check " + sys.argv[1])
