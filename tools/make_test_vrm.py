#!/usr/bin/env python3
# SPDX-License-Identifier: MIT
"""Makes the two VRM test characters from castle-game-engine's avatar.

    python3 tools/make_test_vrm.py [AVATAR_GLTF] [OUT_DIR]

AVATAR_GLTF defaults to castle-game-engine-doc's fps_game avatar (Debian package castle-game-engine-doc,
which tools/setup.sh installs), OUT_DIR to the current directory. Plain python3, standard library only;
the build runs it (tests/CMakeLists.txt), so the derived files are never committed. The same input gives
the same bytes.

What it writes:
  avatar_vrm0.vrm  VRM 0.x: a GLB with extensions.VRM (humanoid.humanBones = [{bone, node}, ...]).
                   VRM 0.x models face -Z, so the avatar, which faces +Z (its left arm on +X), is turned
                   180 degrees about Y: the rotation goes into its top node "Armature" (no joint), and
                   every inverse bind matrix IBM becomes IBM * R^-1, so the bind pose turns with it.
  avatar_vrm1.vrm  VRM 1.0: a GLB with extensions.VRMC_vrm (humanoid.humanBones = {bone: {node}}),
                   facing +Z like glTF, the avatar as it is.

Both keep the avatar's nodes, its skin (joints and inverse bind matrices) and its five animations, and
drop the mesh, its node and the materials (the avatar has no images): a character reader needs the
skin and the skeleton only, and the files stay small (under 200 KB each, from 700 KB). Without a mesh
they are test files, not avatars a VRM viewer shows. They are not complete VRM avatars in another way
too: the avatar has no hand bones (and no chest, neck or toes), which VRM requires, so humanBones lists
the bones it has.

The bone mapping comes from the avatar's bone names (castle-game-engine's examples/fps_game/data/
avatar/avatar.gltf, exported from its avatar.blend):
  Corpse          the root bone, from behind the chest forward to the chest: hips (the root joint)
  CorpseToNeck    from the chest to the base of the neck: spine
  Neck            from the base of the neck up, the last bone: head
  CorpseToArm.L/R from the chest out to the shoulder: left/rightShoulder
  Arm1.L/R        upper arm: left/rightUpperArm      Arm2.L/R  forearm: left/rightLowerArm
  Corpse_L/R      from the chest down to the hip joint: no humanoid bone (VRM has none for it)
  Leg1.L/R        thigh: left/rightUpperLeg          Leg2.L/R  shin: left/rightLowerLeg
  Foot.L/R        foot: left/rightFoot

The avatar is castle-game-engine's (Michalis Kamburelis), GPL-2+ or LGPL-2+ with a static linking
exception, as Debian's copyright file for castle-game-engine-doc says; the derived files carry that
licence.
"""

import base64
import json
import os
import struct
import sys

DEFAULT_AVATAR = "/usr/share/doc/castle-game-engine-doc/examples/fps_game/data/avatar/avatar.gltf"
DEFAULT_OUT = "."

# VRM bone -> the avatar's bone name (see the docstring for why).
HUMAN_BONES = [
    ("hips", "Corpse"),
    ("spine", "CorpseToNeck"),
    ("head", "Neck"),
    ("leftShoulder", "CorpseToArm.L"),
    ("leftUpperArm", "Arm1.L"),
    ("leftLowerArm", "Arm2.L"),
    ("rightShoulder", "CorpseToArm.R"),
    ("rightUpperArm", "Arm1.R"),
    ("rightLowerArm", "Arm2.R"),
    ("leftUpperLeg", "Leg1.L"),
    ("leftLowerLeg", "Leg2.L"),
    ("leftFoot", "Foot.L"),
    ("rightUpperLeg", "Leg1.R"),
    ("rightLowerLeg", "Leg2.R"),
    ("rightFoot", "Foot.R"),
]

AUTHOR = "Michalis Kamburelis (castle-game-engine); converted by AnimeraMera tools/make_test_vrm.py"
LICENSE_URL = "https://www.gnu.org/licenses/old-licenses/gpl-2.0.html"

COMPONENT_SIZE = {5120: 1, 5121: 1, 5122: 2, 5123: 2, 5125: 4, 5126: 4}
TYPE_WIDTH = {"SCALAR": 1, "VEC2": 2, "VEC3": 3, "VEC4": 4, "MAT2": 4, "MAT3": 9, "MAT4": 16}


def load_gltf(path):
    with open(path, "rb") as f:
        gltf = json.load(f)
    buffers = []
    for buffer in gltf["buffers"]:
        uri = buffer["uri"]
        if uri.startswith("data:"):
            buffers.append(base64.b64decode(uri.split(",", 1)[1]))
        else:
            with open(os.path.join(os.path.dirname(path), uri), "rb") as f:
                buffers.append(f.read())
    return gltf, buffers


def accessor_bytes(gltf, buffers, index):
    """The accessor's elements, tightly packed."""
    a = gltf["accessors"][index]
    view = gltf["bufferViews"][a["bufferView"]]
    data = buffers[view["buffer"]]
    element = COMPONENT_SIZE[a["componentType"]] * TYPE_WIDTH[a["type"]]
    stride = view.get("byteStride", element)
    start = view.get("byteOffset", 0) + a.get("byteOffset", 0)
    return b"".join(data[start + i * stride:start + i * stride + element] for i in range(a["count"]))


def mat_mul(a, b):
    """4x4 matrices as lists of rows."""
    return [[sum(a[i][k] * b[k][j] for k in range(4)) for j in range(4)] for i in range(4)]


def quat_mul(a, b):
    """Hamilton product of (x, y, z, w) quaternions: a * b applies b first."""
    ax, ay, az, aw = a
    bx, by, bz, bw = b
    return [aw * bx + ax * bw + ay * bz - az * by, aw * by + ay * bw + az * bx - ax * bz,
            aw * bz + az * bw + ax * by - ay * bx, aw * bw - ax * bx - ay * by - az * bz]


def turn_about_y(gltf, buffers, ibm_accessor):
    """Turns the whole character 180 degrees about Y: the top nodes and the bind pose."""
    top = set(range(len(gltf["nodes"])))
    for node in gltf["nodes"]:
        top -= set(node.get("children", []))
    turn = [0.0, 1.0, 0.0, 0.0]  # x y z w: 180 degrees about Y
    for index in sorted(top):
        node = gltf["nodes"][index]
        assert "matrix" not in node, "top nodes with a matrix are not handled"
        node["rotation"] = quat_mul(turn, node.get("rotation", [0.0, 0.0, 0.0, 1.0]))
        x, y, z = node.get("translation", [0.0, 0.0, 0.0])
        if (x, y, z) != (0.0, 0.0, 0.0):
            node["translation"] = [-x, y, -z]
    # The bind pose B turns to R B, so IBM = B^-1 becomes B^-1 R^-1 = IBM R^-1, and R^-1 = R here.
    r = [[-1.0, 0.0, 0.0, 0.0], [0.0, 1.0, 0.0, 0.0], [0.0, 0.0, -1.0, 0.0], [0.0, 0.0, 0.0, 1.0]]
    data = buffers[ibm_accessor]
    out = bytearray()
    for k in range(len(data) // 64):
        m = struct.unpack_from("<16f", data, 64 * k)
        rows = [[m[col * 4 + row] for col in range(4)] for row in range(4)]  # glTF is column-major
        turned = mat_mul(rows, r)
        out += struct.pack("<16f", *[turned[row][col] for col in range(4) for row in range(4)])
    buffers[ibm_accessor] = bytes(out)


def strip(gltf, buffers):
    """The avatar without its mesh: nodes (less the mesh's), skin, animations; one packed buffer."""
    drop = {i for i, node in enumerate(gltf["nodes"]) if "mesh" in node}
    for i in drop:
        assert not gltf["nodes"][i].get("children"), "a mesh node with children is not handled"
    new_index = {}
    nodes = []
    for i, node in enumerate(gltf["nodes"]):
        if i in drop:
            continue
        new_index[i] = len(nodes)
        nodes.append(dict(node))
    for node in nodes:
        if "children" in node:
            node["children"] = [new_index[c] for c in node["children"] if c not in drop]
            if not node["children"]:
                del node["children"]

    used = []  # old accessor indices, in the order they are first used
    def use(index):
        if index not in used:
            used.append(index)
        return used.index(index)

    skins = []
    for skin in gltf["skins"]:
        s = {"name": skin["name"], "joints": [new_index[j] for j in skin["joints"]]}
        s["inverseBindMatrices"] = use(skin["inverseBindMatrices"])
        if "skeleton" in skin:
            s["skeleton"] = new_index[skin["skeleton"]]
        skins.append(s)
    animations = []
    for animation in gltf.get("animations", []):
        samplers = [{"input": use(s["input"]), "interpolation": s.get("interpolation", "LINEAR"),
                     "output": use(s["output"])} for s in animation["samplers"]]
        channels = [{"sampler": c["sampler"], "target": {"node": new_index[c["target"]["node"]],
                                                          "path": c["target"]["path"]}}
                    for c in animation["channels"] if c["target"]["node"] not in drop]
        animations.append({"name": animation["name"], "channels": channels, "samplers": samplers})

    accessors = []
    packed = {}
    for new, old in enumerate(used):
        a = gltf["accessors"][old]
        data = accessor_bytes(gltf, buffers, old)
        packed[new] = data
        accessor = {"bufferView": new, "componentType": a["componentType"], "count": a["count"], "type": a["type"]}
        for key in ("min", "max"):
            if key in a:
                accessor[key] = a[key]
        accessors.append(accessor)
    scenes = [{"name": s.get("name", "Scene"), "nodes": [new_index[n] for n in s["nodes"] if n not in drop]}
              for s in gltf["scenes"]]
    out = {
        "asset": {"version": "2.0", "generator": "AnimeraMera tools/make_test_vrm.py, from castle-game-engine's "
                  "fps_game avatar.gltf (" + gltf["asset"].get("generator", "") + ")"},
        "scene": gltf.get("scene", 0),
        "scenes": scenes,
        "nodes": nodes,
        "skins": skins,
        "animations": animations,
        "accessors": accessors,
    }
    return out, packed


def pack(out, packed):
    """One buffer holding every accessor's data, each 4-byte aligned, one buffer view each."""
    blob = bytearray()
    views = []
    for index in range(len(out["accessors"])):
        data = packed[index]
        while len(blob) % 4:
            blob += b"\0"
        views.append({"buffer": 0, "byteOffset": len(blob), "byteLength": len(data)})
        blob += data
    while len(blob) % 4:
        blob += b"\0"
    out["bufferViews"] = views
    out["buffers"] = [{"byteLength": len(blob)}]
    return bytes(blob)


def node_by_name(out):
    index = {}
    for i, node in enumerate(out["nodes"]):
        assert node["name"] not in index, "duplicate node name " + node["name"]
        index[node["name"]] = i
    return index


def write_glb(path, gltf, blob):
    text = json.dumps(gltf, separators=(",", ":"), ensure_ascii=False).encode("utf-8")
    while len(text) % 4:
        text += b" "
    length = 12 + 8 + len(text) + 8 + len(blob)
    with open(path, "wb") as f:
        f.write(struct.pack("<4sII", b"glTF", 2, length))
        f.write(struct.pack("<I4s", len(text), b"JSON"))
        f.write(text)
        f.write(struct.pack("<I4s", len(blob), b"BIN\0"))
        f.write(blob)
    print("wrote %s (%d bytes)" % (path, length))


def vrm0_extension(nodes):
    return {
        "exporterVersion": "AnimeraMera tools/make_test_vrm.py",
        "specVersion": "0.0",
        "meta": {
            "title": "castle-game-engine avatar (VRM 0.x test file)",
            "version": "1",
            "author": AUTHOR,
            "reference": "castle-game-engine examples/fps_game/data/avatar/avatar.gltf",
            "allowedUserName": "Everyone",
            "violentUssageName": "Allow",
            "sexualUssageName": "Disallow",
            "commercialUssageName": "Allow",
            "licenseName": "Other",
            "otherLicenseUrl": LICENSE_URL,
        },
        "humanoid": {
            "humanBones": [{"bone": bone, "node": nodes[name], "useDefaultValues": True}
                           for bone, name in HUMAN_BONES],
            "armStretch": 0.05, "legStretch": 0.05, "upperArmTwist": 0.5, "lowerArmTwist": 0.5,
            "upperLegTwist": 0.5, "lowerLegTwist": 0.5, "feetSpacing": 0, "hasTranslationDoF": False,
        },
        "blendShapeMaster": {"blendShapeGroups": []},
        "secondaryAnimation": {"boneGroups": [], "colliderGroups": []},
        "materialProperties": [],
    }


def vrm1_extension(nodes):
    return {
        "specVersion": "1.0",
        "meta": {
            "name": "castle-game-engine avatar (VRM 1.0 test file)",
            "version": "1",
            "authors": [AUTHOR],
            "references": ["castle-game-engine examples/fps_game/data/avatar/avatar.gltf"],
            "licenseUrl": "https://vrm.dev/licenses/1.0/",
            "otherLicenseUrl": LICENSE_URL,
            "avatarPermission": "everyone",
            "allowExcessivelyViolentUsage": False,
            "allowExcessivelySexualUsage": False,
            "commercialUsage": "corporation",
            "allowRedistribution": True,
            "modification": "allowModificationRedistribution",
            "creditNotation": "required",
        },
        "humanoid": {"humanBones": {bone: {"node": nodes[name]} for bone, name in HUMAN_BONES}},
    }


def main():
    avatar = sys.argv[1] if len(sys.argv) > 1 else DEFAULT_AVATAR
    out_dir = sys.argv[2] if len(sys.argv) > 2 else DEFAULT_OUT
    os.makedirs(out_dir, exist_ok=True)
    gltf, buffers = load_gltf(avatar)
    for version in (0, 1):
        out, packed = strip(json.loads(json.dumps(gltf)), buffers)
        if version == 0:
            turn_about_y(out, packed, out["skins"][0]["inverseBindMatrices"])
        blob = pack(out, packed)
        nodes = node_by_name(out)
        if version == 0:
            out["extensionsUsed"] = ["VRM"]
            out["extensions"] = {"VRM": vrm0_extension(nodes)}
        else:
            out["extensionsUsed"] = ["VRMC_vrm"]
            out["extensions"] = {"VRMC_vrm": vrm1_extension(nodes)}
        write_glb(os.path.join(out_dir, "avatar_vrm%d.vrm" % version), out, blob)


if __name__ == "__main__":
    main()
