#!/usr/bin/env python3
# SPDX-License-Identifier: MIT
"""Writes the built-in characters: the seed's two (also the tests' seed case) and the Unity humanoid.
Run from the repository root; the outputs are committed under src/io/characters. `--out DIR` writes
them to DIR instead, e.g. to compare a run with the committed files.

  ipi.bvh        iPi Soft names, BVH (identity rest rotations), T-pose, Y up, centimetres.
  humanik.skel   Maya HumanIK names and Maya's joint convention: every joint's X axis runs along
                 its bone (towards its child, or its end site), so rest rotations differ from
                 the source's everywhere; other proportions and a third spine joint besides.
  unity.skel     The built-in "unity" character: the 55 Unity HumanBodyBones (Unity's names and
                 humanoid hierarchy: eyes, jaw, three joints per finger) in VRM's normalised T-pose,
                 every rest rotation identity, so a VMC stream's local rotations apply to it as
                 they are. Unity space: left-handed, Y up, facing +Z, the character's left side at
                 -X, metres. An adult 1.72 m tall standing on y = 0; unity_character() says where
                 its lengths come from.
"""
import argparse
import math
import os


def sub(a, b): return [a[i] - b[i] for i in range(3)]
def dot(a, b): return sum(a[i] * b[i] for i in range(3))
def cross(a, b): return [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]
def norm(a):
    n = math.sqrt(dot(a, a))
    return [x / n for x in a]


def matrix_to_quat(m):  # m: columns (x axis, y axis, z axis)
    r = [[m[c][r] for c in range(3)] for r in range(3)]  # row-major
    t = r[0][0] + r[1][1] + r[2][2]
    if t > 0:
        s = math.sqrt(t + 1.0) * 2
        return [(r[2][1] - r[1][2]) / s, (r[0][2] - r[2][0]) / s, (r[1][0] - r[0][1]) / s, 0.25 * s]
    i = max(range(3), key=lambda k: r[k][k])
    j, k = (i + 1) % 3, (i + 2) % 3
    s = math.sqrt(1.0 + r[i][i] - r[j][j] - r[k][k]) * 2
    q = [0.0] * 4
    q[i] = 0.25 * s
    q[j] = (r[j][i] + r[i][j]) / s
    q[k] = (r[k][i] + r[i][k]) / s
    q[3] = (r[k][j] - r[j][k]) / s
    return q


def quat_mul(a, b):
    ax, ay, az, aw = a
    bx, by, bz, bw = b
    return [aw * bx + ax * bw + ay * bz - az * by, aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw, aw * bw - ax * bx - ay * by - az * bz]


def quat_conj(q): return [-q[0], -q[1], -q[2], q[3]]


def rotate(q, v):
    p = quat_mul(quat_mul(q, v + [0.0]), quat_conj(q))
    return p[:3]


def fmt(v): return " ".join("%.6f" % (0.0 if abs(x) < 5e-7 else x) for x in v)


# (name, parent, world position); '*' marks an end site of the previous joint.
def humanoid(names, spine, arm, leg, hips_height):
    hips, lower, middle, chest, neck, head = names[:6]
    joints = [(hips, None, [0, hips_height, 0])]
    y = hips_height
    parent = hips
    for name, length in zip([lower, middle, chest], spine):
        y += length
        joints.append((name, parent, [0, y, 0]))
        parent = name
    joints.append((neck, chest, [0, y + 12, 0]))
    joints.append((head, neck, [0, y + 22, 0]))
    ends = {head: [0, y + 40, 0]}
    for side, sign in (("L", 1), ("R", -1)):
        clav, upper, fore, hand, thigh, shin, foot, toe = names[6:14] if side == "L" else names[14:22]
        sy = y + 8
        joints.append((clav, chest, [sign * 3, sy, 0]))
        x = sign * arm[0]
        joints.append((upper, clav, [x, sy, 0]))
        x += sign * arm[1]
        joints.append((fore, upper, [x, sy, 0]))
        x += sign * arm[2]
        joints.append((hand, fore, [x, sy, 0]))
        ends[hand] = [x + sign * arm[3], sy, 0]
        lx = sign * 9
        joints.append((thigh, hips, [lx, hips_height - 6, 0]))
        joints.append((shin, thigh, [lx, hips_height - 6 - leg[0], 0]))
        joints.append((foot, shin, [lx, hips_height - 6 - leg[0] - leg[1], 0]))
        joints.append((toe, foot, [lx, 0, 13]))
        ends[toe] = [lx, 0, 21]
    return joints, ends


IPI = ["Hip", "LowerSpine", "MiddleSpine", "Chest", "Neck", "Head",
       "LClavicle", "LShoulder", "LForearm", "LHand", "LThigh", "LShin", "LFoot", "LToe",
       "RClavicle", "RShoulder", "RForearm", "RHand", "RThigh", "RShin", "RFoot", "RToe"]
HIK = ["Hips", "Spine", "Spine1", "Spine2", "Neck", "Head",
       "LeftShoulder", "LeftArm", "LeftForeArm", "LeftHand", "LeftUpLeg", "LeftLeg", "LeftFoot", "LeftToeBase",
       "RightShoulder", "RightArm", "RightForeArm", "RightHand", "RightUpLeg", "RightLeg", "RightFoot",
       "RightToeBase"]


def write_bvh(path, joints, ends):
    pos = {n: p for n, _, p in joints}
    children = {n: [c for c, p, _ in joints if p == n] for n, _, _ in joints}
    out = ["HIERARCHY"]

    def emit(name, depth):
        ind = "  " * depth
        parent = next(p for n, p, _ in joints if n == name)
        offset = pos[name] if parent is None else sub(pos[name], pos[parent])
        out.append(ind + ("ROOT " if parent is None else "JOINT ") + name)
        out.append(ind + "{")
        out.append(ind + "  OFFSET " + fmt(offset))
        out.append(ind + "  CHANNELS " + ("6 Xposition Yposition Zposition Zrotation Xrotation Yrotation"
                                          if parent is None else "3 Zrotation Xrotation Yrotation"))
        for c in children[name]:
            emit(c, depth + 1)
        if name in ends:
            out.append(ind + "  End Site")
            out.append(ind + "  {")
            out.append(ind + "    OFFSET " + fmt(sub(ends[name], pos[name])))
            out.append(ind + "  }")
        out.append(ind + "}")

    emit(joints[0][0], 0)
    values = len(joints) * 3 + 3
    out += ["MOTION", "Frames: 1", "Frame Time: 0.0333333",
            " ".join(["0"] * 3) .replace("0 0 0", fmt(pos[joints[0][0]])) + " " + " ".join(["0"] * (values - 3))]
    open(path, "w").write("\n".join(out) + "\n")


def write_skel(path, joints, ends, names_primary):
    pos = {n: p for n, _, p in joints}
    children = {n: [c for c, p, _ in joints if p == n] for n, _, _ in joints}
    world = {}
    lines = ["# Maya HumanIK naming; Maya joint convention: each joint's X axis along its bone.",
             "# Generated by tools/make_seed_rigs.py.", "animera-skeleton 1", "name HumanIK",
             "axes up=y,forward=z,hand=right,unit=cm"]
    for name, parent, p in joints:
        kids = children[name]
        aim = pos[names_primary[name]] if name in names_primary else (ends[name] if name in ends else pos[kids[0]])
        x = norm(sub(aim, p))
        ref = [0, 0, 1] if abs(x[2]) < 0.9 else [0, 1, 0]
        z = norm(cross(x, cross(ref, x)))  # ref projected off x
        y = cross(z, x)
        q = matrix_to_quat([x, y, z])
        world[name] = q
        if parent is None:
            local, offset = q, p
        else:
            local = quat_mul(quat_conj(world[parent]), q)
            offset = rotate(quat_conj(world[parent]), sub(p, pos[parent]))
        line = "joint %-14s %-14s offset %s  rotation %s" % (name, parent or "-", fmt(offset),
                                                              " ".join("%.9f" % c for c in local))
        if name in ends:
            line += "  end " + fmt(rotate(quat_conj(q), sub(ends[name], p)))
        lines.append(line)
    open(path, "w").write("\n".join(lines) + "\n")


# The built-in "unity" character: the Unity humanoid in VRM's normalised T-pose (VRMC_vrm-1.0
# tpose.md): arms and the four fingers straight out along X, palms down, thumbs level at 45 degrees
# between X and +Z, legs straight down, feet along +Z, the soles on y = 0, head to feet on z = 0.
# Unity space: the character faces +Z and its right side is +X (up x forward in a left-handed
# frame), so its Left bones lie at -X. Every rest rotation is identity, so an offset is the bone's
# world-space vector, in metres. Below, x is outwards: negated for the left side.
#
# Lengths, for an adult 1.72 m tall, from Drillis and Contini's segment proportions (1966; fig. 4.1
# of Winter, "Biomechanics and Motor Control of Human Movement"), as fractions of the height H: hip
# joint 0.530 H (0.91 m), knee 0.285 H (0.49), ankle 0.039 H (0.07), shoulder 0.818 H (1.41), chin
# 0.870 H (1.50), eyes 0.936 H (1.61), hand 0.108 H (0.19), foot 0.152 H (0.26). The arms are
# shorter than that figure's 0.186 H + 0.146 H, which would make the fingertip span 1.08 H: with
# shoulder joints at +-0.175, upper arm 0.28, forearm 0.25 and hand 0.182 the span is 1.77 m
# (1.03 H, a usual ratio). Phalanges of typical adult lengths, about those of Buryanov and Kotiuk
# (2010, "Proportions of hand segments"), rounded; index, ring and little finger 0.88, 0.95 and 0.74
# of the middle finger. Unity's three thumb bones are its metacarpal and two phalanges. Eyes 64 mm
# apart (the adult interpupillary distance), hip joints 0.17 m apart.
UNITY_SPINE = [  # name, parent, offset, end site
    ("Hips", None, (0, 0.96, 0), None),
    ("Spine", "Hips", (0, 0.09, 0), None),
    ("Chest", "Spine", (0, 0.12, 0), None),
    ("UpperChest", "Chest", (0, 0.13, 0), None),
    ("Neck", "UpperChest", (0, 0.13, 0), None),  # at 1.43, just above the shoulders
    ("Head", "Neck", (0, 0.10, 0), (0, 0.19, 0)),  # skull base at 1.53, crown at 1.72
]
UNITY_EYE = ((0.032, 0.08, 0.08), (0, 0, 0.02))  # at 1.61, looking along +Z
UNITY_JAW = ("Jaw", "Head", (0, 0.02, 0.02), (0, -0.05, 0.08))  # hinge in front of the ear, chin at 1.50
UNITY_ARM = [  # bone, parent, offset, end site; the arm at 1.39
    ("Shoulder", "UpperChest", (0.03, 0.09, 0), None),
    ("UpperArm", "Shoulder", (0.145, 0, 0), None),
    ("LowerArm", "UpperArm", (0.28, 0, 0), None),
    ("Hand", "LowerArm", (0.25, 0, 0), None),
]
# Fingers: where Proximal sits on the hand (index forward, little back), then the Intermediate,
# Distal and end-site steps along the arm.
UNITY_FINGERS = [
    ("Index", (0.084, 0, 0.028), [0.040, 0.023, 0.020]),
    ("Middle", (0.088, 0, 0.009), [0.045, 0.027, 0.022]),  # tip 0.182 from the wrist
    ("Ring", (0.083, 0, -0.010), [0.042, 0.026, 0.021]),
    ("Little", (0.076, 0, -0.028), [0.033, 0.018, 0.019]),
]
# The thumb's Proximal (the metacarpal, from its carpometacarpal joint) a little beyond, forward of
# and below the wrist; its steps are level at 45 degrees, equal outward x and forward z, so 45, 31
# and 25 mm long.
UNITY_THUMB = ((0.025, -0.01, 0.025), [0.032, 0.022, 0.018])
UNITY_LEG = [
    ("UpperLeg", "Hips", (0.085, -0.05, 0), None),  # hip joint at 0.91
    ("LowerLeg", "UpperLeg", (0, -0.42, 0), None),  # knee at 0.49
    ("Foot", "LowerLeg", (0, -0.42, 0), None),  # ankle at 0.07
    ("Toes", "Foot", (0, -0.05, 0.13), (0, -0.02, 0.07)),  # ball of the foot at 0.02, toe tip on y = 0
]


def unity_character():
    """The Unity humanoid's joints, parents first, depth first: [(name, parent, offset, end site)]."""
    joints = list(UNITY_SPINE)
    sides = (("Left", -1), ("Right", 1))

    def out(v, sign): return (sign * v[0], v[1], v[2])

    for side, sign in sides:
        joints.append((side + "Eye", "Head", out(UNITY_EYE[0], sign), UNITY_EYE[1]))
    joints.append(UNITY_JAW)
    for side, sign in sides:
        for bone, parent, offset, end in UNITY_ARM:
            joints.append((side + bone, parent if parent == "UpperChest" else side + parent, out(offset, sign), end))
        fingers = [("Thumb", UNITY_THUMB[0], [(step, 0, step) for step in UNITY_THUMB[1]])]
        fingers += [(f, start, [(step, 0, 0) for step in steps]) for f, start, steps in UNITY_FINGERS]
        for finger, start, steps in fingers:
            prefix = side + finger
            joints.append((prefix + "Proximal", side + "Hand", out(start, sign), None))
            joints.append((prefix + "Intermediate", prefix + "Proximal", out(steps[0], sign), None))
            joints.append((prefix + "Distal", prefix + "Intermediate", out(steps[1], sign), out(steps[2], sign)))
    for side, sign in sides:
        for bone, parent, offset, end in UNITY_LEG:
            joints.append((side + bone, parent if parent == "Hips" else side + parent, out(offset, sign), end))
    return joints


def num(x):
    """%.6f without trailing zeros: 0.96, -0.145, 0."""
    text = ("%.6f" % x).rstrip("0").rstrip(".")
    return "0" if text in ("", "-0") else text


def write_unity_skel(path, joints):
    lines = ["# The built-in \"unity\" character: the 55 Unity HumanBodyBones, with Unity's names and humanoid",
             "# hierarchy, in VRM's normalised T-pose: every rest rotation is identity, as VMC's bone rotations",
             "# assume; arms and fingers straight out along X with the palms down, thumbs level at 45 degrees",
             "# forward, legs straight down, feet along +Z. Unity space: left-handed, Y up, facing +Z, so the",
             "# character's left side is -X; metres. An adult 1.72 m tall, the Hips at 0.96, the toe tips on",
             "# y = 0, mirror-symmetric about x = 0.",
             "# Generated by tools/make_seed_rigs.py (unity_character says where the lengths come from).",
             "animera-skeleton 1", "name Unity", "axes up=y,forward=z,hand=left,unit=m", ""]
    for name, parent, offset, end in joints:
        line = "joint %-23s %-23s offset %s" % (name, parent or "-", " ".join(num(c) for c in offset))
        if end is not None:
            line = "%-78s end %s" % (line, " ".join(num(c) for c in end))
        lines.append(line.rstrip())
    open(path, "w").write("\n".join(lines) + "\n")


parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
parser.add_argument("--out", default="src/io/characters", help="the directory to write into (default: %(default)s)")
out_dir = parser.parse_args().out
os.makedirs(out_dir, exist_ok=True)

ipi, ipi_ends = humanoid(IPI, [10, 12, 12], [13, 27, 25, 18], [44, 42], 96)
write_bvh(os.path.join(out_dir, "ipi.bvh"), ipi, ipi_ends)
hik, hik_ends = humanoid(HIK, [8, 11, 13], [14, 29, 26, 17], [46, 44], 99)
# Branch joints aim at their spine child, as Maya's orient-joint tool does.
write_skel(os.path.join(out_dir, "humanik.skel"), hik, hik_ends, {"Hips": "Spine", "Spine2": "Neck"})
write_unity_skel(os.path.join(out_dir, "unity.skel"), unity_character())
