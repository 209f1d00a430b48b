#!/usr/bin/env python3
# SPDX-License-Identifier: MIT
"""Writes the seed's two built-in characters (also the tests' seed case). Run from the repository
root; the outputs are committed under src/io/characters. `--out DIR` writes them to DIR instead, e.g.
to compare a run with the committed files. The built-in "unity" is written in code instead
(src/rig/unity_humanoid.cc), where VMC reads it too.

  ipi.bvh        iPi Soft names, BVH (identity rest rotations), T-pose, Y up, centimetres.
  humanik.skel   Maya HumanIK names and Maya's joint convention: every joint's X axis runs along
                 its bone (towards its child, or its end site), so rest rotations differ from
                 the source's everywhere; other proportions and a third spine joint besides.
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


parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
parser.add_argument("--out", default="src/io/characters", help="the directory to write into (default: %(default)s)")
out_dir = parser.parse_args().out
os.makedirs(out_dir, exist_ok=True)

ipi, ipi_ends = humanoid(IPI, [10, 12, 12], [13, 27, 25, 18], [44, 42], 96)
write_bvh(os.path.join(out_dir, "ipi.bvh"), ipi, ipi_ends)
hik, hik_ends = humanoid(HIK, [8, 11, 13], [14, 29, 26, 17], [46, 44], 99)
# Branch joints aim at their spine child, as Maya's orient-joint tool does.
write_skel(os.path.join(out_dir, "humanik.skel"), hik, hik_ends, {"Hips": "Spine", "Spine2": "Neck"})
