# SPDX-License-Identifier: MIT
"""Writes the FBX characters under tests/data/characters that tests/fbx*_test.cc read.

  avatar.fbx  Castle Game Engine's humanoid avatar (Debian's castle-game-engine-doc,
              examples/fps_game/data/avatar/avatar.gltf) imported by Blender's glTF importer and written
              by Blender's FBX exporter: an armature, its skinned mesh and the five animations as takes.
              Needs Blender (Debian's blender 3.4 and python3-numpy).
  pivots.fbx  A small rig written here as ASCII FBX 7.4, with what Blender never writes: pre and post
              rotations, rotation and scaling pivots and offsets, a ZYX rotation order, a scaled parent, Z up
              and inches, and two takes. Plain Python; the test recomputes every number from the FBX formula.
  pivots_take_only.fbx  The same nodes and takes without the skinned mesh: an animation-only FBX.
  avatar.blender.txt  What Blender's own FBX importer reads from avatar.fbx: each bone's rest world
              transform, for the test to compare the FBX reader with.

Regenerate both (CI never runs this; the committed files are what the tests read):

  blender --background --factory-startup --python tools/make_test_fbx.py -- tests/data/characters

or only the pivots files, without Blender:

  python3 tools/make_test_fbx.py tests/data/characters

What Blender does on the way, and why the options below:
  - Debian's Blender 3.4 glTF importer still uses numpy.bool, which numpy 1.24 removed; the alias is put
    back before importing.
  - The scene runs at 25 frames a second, the rate the avatar's keys are at (0.04 s apart), so every key
    lands on a frame and the FBX takes keep them (the FBX exporter samples whole frames).
  - The glTF importer's defaults are kept: it makes the bind pose (from the inverse bind matrices, "guess
    original bind pose") the armature's rest, and its "Blender" bone heuristic turns each edit bone 90
    degrees about X, which exactly undoes its own Y-up to Z-up change of each bone's frame, so the FBX
    joint frames are the glTF's.
  - The pose bones are set to the glTF's node transforms (the glTF's node pose is not its bind pose: the
    arms and legs are posed), as a glTF viewer shows it; so the FBX's node pose is the glTF's node pose and
    its bind pose the glTF's bind pose. The importer's own pose is the first animation's last evaluated
    frame, so the pose is taken from a second import of the glTF without its animations.
  - The FBX exporter's defaults for axes (Y up, -Z forward: the data is turned to Y up in the armature
    object's transform) and units (scale 100 on the armature object, UnitScaleFactor 1: centimetres);
    no leaf bones (they would be extra joints), every action as its own take, Blender's default key
    simplification (so a reader must interpolate).
"""
import json
import math
import os
import sys

AVATAR = "/usr/share/doc/castle-game-engine-doc/examples/fps_game/data/avatar/avatar.gltf"
KTIME_PER_SECOND = 46186158000  # FBX time unit


def output_dir():
    args = sys.argv[sys.argv.index("--") + 1:] if "--" in sys.argv else sys.argv[1:]
    if len(args) != 1:
        sys.exit("usage: blender --background --factory-startup --python tools/make_test_fbx.py -- OUT_DIR\n"
                 "   or: python3 tools/make_test_fbx.py OUT_DIR   (the pivots files only)")
    os.makedirs(args[0], exist_ok=True)
    return args[0]


# --- avatar.fbx, through Blender -----------------------------------------------------------------------


def write_avatar(out_dir):
    import bpy
    import numpy
    if not hasattr(numpy, "bool"):
        numpy.bool = bool

    bpy.ops.wm.read_factory_settings(use_empty=True)
    bpy.context.scene.render.fps = 25
    bpy.context.scene.render.fps_base = 1

    # The node pose first: the glTF without animations (its buffer is embedded, so the copy stands alone).
    with open(AVATAR) as f:
        gltf = json.load(f)
    gltf.pop("animations", None)
    still = os.path.join(bpy.app.tempdir, "avatar_still.gltf")
    with open(still, "w") as f:
        json.dump(gltf, f)
    bpy.ops.import_scene.gltf(filepath=still)
    arm = next(o for o in bpy.data.objects if o.type == 'ARMATURE')
    pose = {b.name: b.matrix_basis.copy() for b in arm.pose.bones}
    for ob in list(bpy.data.objects):
        bpy.data.objects.remove(ob, do_unlink=True)
    for block in (bpy.data.armatures, bpy.data.meshes, bpy.data.materials):
        for item in list(block):
            block.remove(item)

    bpy.ops.import_scene.gltf(filepath=AVATAR)
    arm = next(o for o in bpy.data.objects if o.type == 'ARMATURE')
    arm.animation_data.action = None
    for b in arm.pose.bones:
        b.matrix_basis = pose[b.name]
    bpy.context.scene.frame_set(1)

    path = os.path.join(out_dir, "avatar.fbx")
    bpy.ops.export_scene.fbx(
        filepath=path, object_types={'ARMATURE', 'MESH'}, add_leaf_bones=False, use_armature_deform_only=False,
        bake_anim=True, bake_anim_use_all_actions=True, bake_anim_use_nla_strips=False,
        bake_anim_force_startend_keying=True, path_mode='STRIP', embed_textures=False)
    print("wrote", path, os.path.getsize(path), "bytes")
    write_blender_reading(out_dir, path)


def write_blender_reading(out_dir, fbx_path):
    # What Blender itself reads from avatar.fbx: its FBX importer's rest pose, for the test to compare the
    # FBX reader with. Blender turns the armature into its own axes (Z up, facing -Y, metres) and keeps each
    # bone's frame, so its world rotations are ours with the axis change applied on the left.
    import bpy
    bpy.ops.wm.read_factory_settings(use_empty=True)
    bpy.ops.import_scene.fbx(filepath=fbx_path)
    arm = next(o for o in bpy.data.objects if o.type == 'ARMATURE')
    lines = ["# Blender %s's FBX importer on avatar.fbx (tools/make_test_fbx.py): every bone's rest world" % bpy.app.version_string,
             "# transform in Blender's axes (Z up, facing -Y, right-handed, metres).",
             "# bone  x y z  qx qy qz qw"]
    for bone in arm.data.bones:
        m = arm.matrix_world @ bone.matrix_local
        t, q = m.to_translation(), m.to_quaternion()
        lines.append(" ".join([bone.name] + [repr(v) for v in (t.x, t.y, t.z, q.x, q.y, q.z, q.w)]))
    path = os.path.join(out_dir, "avatar.blender.txt")
    with open(path, "w") as f:
        f.write("\n".join(lines) + "\n")
    print("wrote", path)


# --- pivots.fbx, by hand ---------------------------------------------------------------------------------
# Matrices are lists of rows, column vectors (v' = M v), angles in degrees.


def mat_mul(*ms):
    out = ms[0]
    for m in ms[1:]:
        out = [[sum(out[r][k] * m[k][c] for k in range(4)) for c in range(4)] for r in range(4)]
    return out


def identity():
    return [[1.0 if r == c else 0.0 for c in range(4)] for r in range(4)]


def translation(v):
    m = identity()
    for i in range(3):
        m[i][3] = float(v[i])
    return m


def scaling(v):
    m = identity()
    for i in range(3):
        m[i][i] = float(v[i])
    return m


def rotation_about(axis, degrees):
    c, s = math.cos(math.radians(degrees)), math.sin(math.radians(degrees))
    m = identity()
    i, j = [(1, 2), (2, 0), (0, 1)][axis]
    m[i][i], m[i][j], m[j][i], m[j][j] = c, -s, s, c
    return m


def euler(angles, order="XYZ"):
    # FBX's eEulerXYZ turns about X first: R = Rz Ry Rx.
    m = identity()
    for axis in order:
        k = "XYZ".index(axis)
        m = mat_mul(rotation_about(k, angles[k]), m)
    return m


def inverse_rigid_scaled(m):
    # General 4x4 inverse (Gauss-Jordan); the matrices here are small and well conditioned.
    a = [row[:] + [1.0 if r == c else 0.0 for c in range(4)] for r, row in enumerate(m)]
    for col in range(4):
        pivot = max(range(col, 4), key=lambda r: abs(a[r][col]))
        a[col], a[pivot] = a[pivot], a[col]
        p = a[col][col]
        a[col] = [v / p for v in a[col]]
        for r in range(4):
            if r != col:
                f = a[r][col]
                a[r] = [v - f * w for v, w in zip(a[r], a[col])]
    return [row[4:] for row in a]


ORDERS = {"XYZ": 0, "XZY": 1, "YZX": 2, "YXZ": 3, "ZXY": 4, "ZYX": 5}


class Node:
    def __init__(self, uid, name, kind, parent=None, **props):
        self.uid, self.name, self.kind, self.parent = uid, name, kind, parent
        self.t = props.get("t", (0, 0, 0))
        self.r = props.get("r", (0, 0, 0))
        self.s = props.get("s", (1, 1, 1))
        self.order = props.get("order", "XYZ")
        self.pre = props.get("pre", (0, 0, 0))
        self.post = props.get("post", (0, 0, 0))
        self.roff = props.get("roff", (0, 0, 0))
        self.rpivot = props.get("rpivot", (0, 0, 0))
        self.soff = props.get("soff", (0, 0, 0))
        self.spivot = props.get("spivot", (0, 0, 0))

    def local(self):
        # T * Roff * Rp * Rpre * R * Rpost^-1 * Rp^-1 * Soff * Sp * S * Sp^-1 (FBX SDK, "Computing
        # transformation matrix"); pre and post rotations are always XYZ.
        neg = lambda v: tuple(-x for x in v)
        return mat_mul(translation(self.t), translation(self.roff), translation(self.rpivot), euler(self.pre),
                       euler(self.r, self.order), inverse_rigid_scaled(euler(self.post)), translation(neg(self.rpivot)),
                       translation(self.soff), translation(self.spivot), scaling(self.s), translation(neg(self.spivot)))

    def world(self):
        return self.local() if self.parent is None else mat_mul(self.parent.world(), self.local())


def fbx_number(x):
    text = repr(float(x))
    return text[:-2] if text.endswith(".0") else text


def fbx_matrix(m):
    # FBX stores a matrix column by column (the translation is the 13th to 15th value).
    return ",".join(fbx_number(m[r][c]) for c in range(4) for r in range(4))


def write_pivots(out_dir, file_name, with_mesh):
    rig = Node(100, "Rig", "Null", t=(0, 0, 0), r=(90, 0, 0), s=(2, 2, 2))
    hips = Node(101, "Hips", "LimbNode", rig, t=(0, 40, 0), r=(0, 30, 0), pre=(-90, 0, 0))
    spine = Node(102, "Spine", "LimbNode", hips, t=(0, 0, 10), r=(10, 0, 0), pre=(0, 0, 90), post=(0, 45, 0),
                 roff=(1, 2, 3), rpivot=(0.5, -1, 0.25), soff=(0.25, 0, 0), spivot=(0.1, 0.2, 0.3))
    head = Node(103, "Head", "LimbNode", spine, t=(12, 0, 0), r=(5, 10, 15), order="ZYX", pre=(0, 0, -90))
    head_end = Node(104, "Head_end", "LimbNode", head, t=(0, 8, 0))
    arm = Node(105, "Arm", "LimbNode", spine, t=(10, 2, 0), r=(0, 0, 0), pre=(0, 0, -60), post=(30, 0, 0))
    body = Node(106, "Body", "Mesh")
    nodes = [rig, hips, spine, head, head_end, arm] + ([body] if with_mesh else [])
    bones = [hips, spine, head, arm] if with_mesh else []

    lines = [
        "; FBX 7.4.0 project file",
        "; Written by AnimeraMera tools/make_test_fbx.py: a rig with pivots, pre and post rotations.",
        "; ----------------------------------------------------",
        "",
        "FBXHeaderExtension:  {",
        "\tFBXHeaderVersion: 1003",
        "\tFBXVersion: 7400",
        '\tCreator: "AnimeraMera tools/make_test_fbx.py"',
        "}",
        "GlobalSettings:  {",
        "\tVersion: 1000",
        "\tProperties70:  {",
        # Z up, facing -Y, right-handed (Blender's and 3ds Max's axes), inches, 30 frames a second.
        '\t\tP: "UpAxis", "int", "Integer", "",2',
        '\t\tP: "UpAxisSign", "int", "Integer", "",1',
        '\t\tP: "FrontAxis", "int", "Integer", "",1',
        '\t\tP: "FrontAxisSign", "int", "Integer", "",-1',
        '\t\tP: "CoordAxis", "int", "Integer", "",0',
        '\t\tP: "CoordAxisSign", "int", "Integer", "",1',
        '\t\tP: "UnitScaleFactor", "double", "Number", "",2.54',
        '\t\tP: "OriginalUnitScaleFactor", "double", "Number", "",2.54',
        '\t\tP: "TimeMode", "enum", "", "",6',
        '\t\tP: "TimeSpanStart", "KTime", "Time", "",0',
        '\t\tP: "TimeSpanStop", "KTime", "Time", "",%d' % KTIME_PER_SECOND,
        "\t}",
        "}",
        "",
        "Objects:  {",
    ]

    def vector_prop(name, v, animatable=False):
        kind = '"%s", "", "A"' % name if animatable else '"Vector3D", "Vector", ""'
        return '\t\tP: "%s", %s,%s' % (name, kind, ",".join(fbx_number(x) for x in v))

    for n in nodes:
        lines.append('\tModel: %d, "Model::%s", "%s" {' % (n.uid, n.name, n.kind))
        lines.append("\t\tVersion: 232")
        lines.append("\t\tProperties70:  {")
        props = ['\t\tP: "RotationActive", "bool", "", "",1',
                 '\t\tP: "RotationOrder", "enum", "", "",%d' % ORDERS[n.order]]
        for name, v, default in (("PreRotation", n.pre, (0, 0, 0)), ("PostRotation", n.post, (0, 0, 0)),
                                 ("RotationOffset", n.roff, (0, 0, 0)), ("RotationPivot", n.rpivot, (0, 0, 0)),
                                 ("ScalingOffset", n.soff, (0, 0, 0)), ("ScalingPivot", n.spivot, (0, 0, 0))):
            if tuple(v) != default:
                props.append(vector_prop(name, v))
        props.append(vector_prop("Lcl Translation", n.t, True))
        props.append(vector_prop("Lcl Rotation", n.r, True))
        props.append(vector_prop("Lcl Scaling", n.s, True))
        lines += ["\t" + p for p in props]
        lines += ["\t\t}", "\t}"]
        if n.kind == "LimbNode":
            lines += ['\tNodeAttribute: %d, "NodeAttribute::%s", "LimbNode" {' % (n.uid + 1000, n.name),
                      '\t\tTypeFlags: "Skeleton"', "\t}"]

    # One triangle, each corner on one bone (Arm shares the last): enough for assimp to make the bones.
    lines += [] if not with_mesh else ['\tGeometry: 300, "Geometry::Body", "Mesh" {',
              "\t\tVertices: *9 {", "\t\t\ta: 0,0,0,1,0,0,0,1,0", "\t\t}",
              "\t\tPolygonVertexIndex: *3 {", "\t\t\ta: 0,1,-3", "\t\t}",
              "\t\tGeometryVersion: 124", "\t}",
              '\tDeformer: 400, "Deformer::Skin", "Skin" {', "\t\tVersion: 101", "\t\tLink_DeformAcuracy: 50", "\t}"]
    mesh_world = body.world()
    for i, bone in enumerate(bones):
        link = bone.world()
        transform = mat_mul(inverse_rigid_scaled(link), mesh_world)
        lines += ['\tDeformer: %d, "SubDeformer::%s", "Cluster" {' % (401 + i, bone.name),
                  "\t\tVersion: 100",
                  "\t\tIndexes: *1 {", "\t\t\ta: %d" % min(i, 2), "\t\t}",
                  "\t\tWeights: *1 {", "\t\t\ta: 1", "\t\t}",
                  "\t\tTransform: *16 {", "\t\t\ta: " + fbx_matrix(transform), "\t\t}",
                  "\t\tTransformLink: *16 {", "\t\t\ta: " + fbx_matrix(link), "\t\t}",
                  "\t}"]

    # The take "Wave", one second: Hips rises 40 -> 50 (root motion through a PreRotation), Spine turns
    # about X 10 -> 40 (through its pivots), Arm turns about Z 0 -> 90 (pre and post rotation). "Still"
    # holds one key.
    curves = []  # (uid, values, times)
    conns = []
    def take(stack_uid, name, seconds, animations):
        nonlocal lines
        stop = int(round(seconds * KTIME_PER_SECOND))
        lines += ['\tAnimationStack: %d, "AnimStack::%s", "" {' % (stack_uid, name), "\t\tProperties70:  {",
                  '\t\t\tP: "LocalStart", "KTime", "Time", "",0', '\t\t\tP: "LocalStop", "KTime", "Time", "",%d' % stop,
                  "\t\t}", "\t}",
                  '\tAnimationLayer: %d, "AnimLayer::BaseLayer", "" {' % (stack_uid + 1), "\t}"]
        conns.append('\tC: "OO",%d,%d' % (stack_uid + 1, stack_uid))
        uid = stack_uid + 2
        for node, prop, axis, times, values in animations:
            static = {"Lcl Translation": node.t, "Lcl Rotation": node.r}[prop]
            lines += ['\tAnimationCurveNode: %d, "AnimCurveNode::%s", "" {' % (uid, "T" if "Transl" in prop else "R"),
                      "\t\tProperties70:  {"]
            for k, a in enumerate("XYZ"):
                lines.append('\t\t\tP: "d|%s", "Number", "", "A",%s' % (a, fbx_number(static[k])))
            lines += ["\t\t}", "\t}"]
            lines += ['\tAnimationCurve: %d, "AnimCurve::", "" {' % (uid + 1),
                      "\t\tDefault: %s" % fbx_number(values[0]), "\t\tKeyVer: 4009",
                      "\t\tKeyTime: *%d {" % len(times),
                      "\t\t\ta: " + ",".join(str(int(round(t * KTIME_PER_SECOND))) for t in times), "\t\t}",
                      "\t\tKeyValueFloat: *%d {" % len(values), "\t\t\ta: " + ",".join(fbx_number(v) for v in values),
                      "\t\t}",
                      "\t\tKeyAttrFlags: *1 {", "\t\t\ta: 260", "\t\t}",  # linear interpolation
                      "\t\tKeyAttrDataFloat: *4 {", "\t\t\ta: 0,0,0,0", "\t\t}",
                      "\t\tKeyAttrRefCount: *1 {", "\t\t\ta: %d" % len(times), "\t\t}", "\t}"]
            conns.append('\tC: "OO",%d,%d' % (uid, stack_uid + 1))
            conns.append('\tC: "OP",%d,%d, "%s"' % (uid, node.uid, prop))
            conns.append('\tC: "OP",%d,%d, "d|%s"' % (uid + 1, uid, axis))
            uid += 2

    take(500, "Wave", 1.0, [(hips, "Lcl Translation", "Y", [0, 1], [40, 50]),
                            (spine, "Lcl Rotation", "X", [0, 1], [10, 40]),
                            (arm, "Lcl Rotation", "Z", [0, 0.5, 1], [0, 30, 90])])
    take(600, "Still", 0.0, [(arm, "Lcl Rotation", "Z", [0], [20])])
    lines.append("}")
    lines += ["", "Connections:  {"]
    for n in nodes:
        lines.append('\tC: "OO",%d,%d' % (n.uid, n.parent.uid if n.parent else 0))
        if n.kind == "LimbNode":
            lines.append('\tC: "OO",%d,%d' % (n.uid + 1000, n.uid))
    if with_mesh:
        lines += ['\tC: "OO",300,%d' % body.uid, '\tC: "OO",400,300']
    for i, bone in enumerate(bones):
        lines += ['\tC: "OO",%d,400' % (401 + i), '\tC: "OO",%d,%d' % (bone.uid, 401 + i)]
    lines += conns
    lines.append("}")
    path = os.path.join(out_dir, file_name)
    with open(path, "w") as f:
        f.write("\n".join(lines) + "\n")
    print("wrote", path, os.path.getsize(path), "bytes")


def main():
    out_dir = output_dir()
    write_pivots(out_dir, "pivots.fbx", with_mesh=True)
    write_pivots(out_dir, "pivots_take_only.fbx", with_mesh=False)
    try:
        import bpy  # noqa: F401
    except ImportError:
        print("not running in Blender: avatar.fbx left as it is")
        return
    write_avatar(out_dir)


main()
