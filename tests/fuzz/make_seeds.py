#!/usr/bin/env python3
# SPDX-License-Identifier: MIT
"""Seeds copied from real files, for the fuzz targets (make_seeds.cc writes the built ones).

  bvh        the CMU captures whole and trimmed to a few frames, the built-in and test-data BVH files
  skel       the built-in and test-data .skel files
  character  all of those, the small self-contained glTF files of assimp's test models, castle-game-engine's
             humanoid avatar repacked as a .glb holding its skeleton alone, and small VRM 0.x and 1.0 files
  fbx        the project's FBX test characters (ASCII, small), assimp's FBX test models up to 128 KiB (binary
             and ASCII, compressed and uncompressed arrays), and a take whose curve turns 1e23 degrees
  server_config  the example configuration of docs/server.md, as written and made loadable
  joint_map  map files from tests/data, if any

Trimmed copies matter most: a 2 MB capture takes the fuzzer a long time per run, and only the first bytes
of a long file survive -max_len.
"""
import argparse
import base64
import json
import pathlib
import struct
import subprocess
import sys
import tempfile


def write(out, target, name, data):
    directory = out / target
    directory.mkdir(parents=True, exist_ok=True)
    (directory / name).write_bytes(data if isinstance(data, bytes) else data.encode())


def trim_bvh(text, frames):
    """The hierarchy and the first `frames` motion lines, with the Frames: header to match."""
    head, sep, motion = text.partition("MOTION")
    if not sep:
        return text
    lines = motion.splitlines()
    body = [l for l in lines[1:] if l.strip()]
    kept = [l for l in body if not l.startswith(("Frames:", "Frame Time:"))][:frames]
    frame_time = next((l for l in body if l.startswith("Frame Time:")), "Frame Time: 0.033333")
    return head + "MOTION\nFrames: %d\n%s\n%s\n" % (len(kept), frame_time, "\n".join(kept))


def glb(document, binary):
    """A binary glTF container: the JSON chunk, then the BIN chunk, each padded to 4 bytes."""
    text = json.dumps(document, separators=(",", ":")).encode()
    text += b" " * (-len(text) % 4)
    binary += b"\0" * (-len(binary) % 4)
    chunks = struct.pack("<II", len(text), 0x4E4F534A) + text
    if binary:
        chunks += struct.pack("<II", len(binary), 0x004E4942) + binary
    return struct.pack("<4sII", b"glTF", 2, 12 + len(chunks)) + chunks


def skeleton_only(document, buffer, animations=None):
    """The nodes, skins and animations (the first `animations` of them, when given) of a glTF document,
    with only the accessors they use, in one new buffer: meshes, materials, textures and images dropped."""
    document = dict(document, animations=document.get("animations", [])[:animations])
    used = set()
    for skin in document.get("skins", []):
        if "inverseBindMatrices" in skin:
            used.add(skin["inverseBindMatrices"])
    for animation in document.get("animations", []):
        for sampler in animation.get("samplers", []):
            used.update((sampler["input"], sampler["output"]))
    accessors, views, data, remap = [], [], bytearray(), {}
    for index in sorted(used):
        accessor = dict(document["accessors"][index])
        view = document["bufferViews"][accessor.pop("bufferView")]
        start = view.get("byteOffset", 0)
        chunk = buffer[start:start + view["byteLength"]]
        data += b"\0" * (-len(data) % 4)
        views.append({"buffer": 0, "byteOffset": len(data), "byteLength": len(chunk)})
        data += chunk
        accessor["bufferView"] = len(views) - 1
        remap[index] = len(accessors)
        accessors.append(accessor)
    nodes = [{k: v for k, v in n.items() if k not in ("mesh", "camera")} for n in document["nodes"]]
    skins = []
    for skin in document.get("skins", []):
        skin = dict(skin)
        if "inverseBindMatrices" in skin:
            skin["inverseBindMatrices"] = remap[skin["inverseBindMatrices"]]
        skins.append(skin)
    animations = []
    for animation in document.get("animations", []):
        animation = json.loads(json.dumps(animation))
        for sampler in animation["samplers"]:
            sampler["input"], sampler["output"] = remap[sampler["input"]], remap[sampler["output"]]
        animations.append(animation)
    result = {"asset": document["asset"], "scene": document.get("scene", 0), "scenes": document.get("scenes", []),
              "nodes": nodes, "skins": skins, "animations": animations, "accessors": accessors,
              "bufferViews": views, "buffers": [{"byteLength": len(data)}]}
    for key in ("extensions", "extensionsUsed"):  # a VRM's humanoid map refers to nodes only
        if key in document:
            result[key] = document[key]
    return result, bytes(data)


def buffer_bytes(document, directory):
    """The bytes of a .gltf's first buffer: its data: URI decoded, or the file it names."""
    uri = document["buffers"][0]["uri"]
    if uri.startswith("data:"):
        return base64.b64decode(uri.split(",", 1)[1])
    return (directory / uri).read_bytes()


def read_glb(data):
    """The JSON document and the BIN chunk of a binary glTF container."""
    magic, _, length = struct.unpack_from("<4sII", data)
    assert magic == b"glTF", "not a GLB"
    offset, document, binary = 12, None, b""
    while offset + 8 <= length:
        size, kind = struct.unpack_from("<II", data, offset)
        chunk = data[offset + 8:offset + 8 + size]
        if kind == 0x4E4F534A:
            document = json.loads(chunk)
        elif kind == 0x004E4942:
            binary = chunk
        offset += 8 + size
    return document, binary


def tiny_vrm(version):
    """Three joints (hips, spine, head) in one skin, with identity inverse bind matrices inline, and a
    VRM humanoid map: 0.x ("VRM") or 1.0 ("VRMC_vrm")."""
    identity = struct.pack("<16f", 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1)
    data = identity * 3
    document = {
        "asset": {"version": "2.0", "generator": "make_seeds.py"},
        "scene": 0,
        "scenes": [{"nodes": [0]}],
        "nodes": [
            {"name": "Hips", "translation": [0, 0.9, 0], "children": [1]},
            {"name": "Spine", "translation": [0, 0.1, 0], "children": [2]},
            {"name": "Head", "translation": [0, 0.5, 0], "rotation": [0, 0, 0, 1]},
        ],
        "skins": [{"joints": [0, 1, 2], "inverseBindMatrices": 0, "skeleton": 0}],
        "accessors": [{"bufferView": 0, "componentType": 5126, "count": 3, "type": "MAT4"}],
        "bufferViews": [{"buffer": 0, "byteOffset": 0, "byteLength": len(data)}],
        "buffers": [{"byteLength": len(data),
                     "uri": "data:application/octet-stream;base64," + base64.b64encode(data).decode()}],
    }
    if version == 0:
        document["extensionsUsed"] = ["VRM"]
        document["extensions"] = {"VRM": {"specVersion": "0.0", "humanoid": {"humanBones": [
            {"bone": "hips", "node": 0}, {"bone": "spine", "node": 1}, {"bone": "head", "node": 2}]}}}
    else:
        document["extensionsUsed"] = ["VRMC_vrm"]
        document["extensions"] = {"VRMC_vrm": {"specVersion": "1.0", "humanoid": {"humanBones": {
            "hips": {"node": 0}, "spine": {"node": 1}, "head": {"node": 2}}}}}
    return json.dumps(document, indent=1)


def indented_blocks(markdown):
    """The code blocks of a Markdown text that are indented by four spaces, without the indent."""
    blocks, current = [], []
    for line in markdown.splitlines() + [""]:
        if line.startswith("    ") or (current and not line.strip()):
            current.append(line[4:])
        elif current:
            blocks.append("\n".join(current).strip("\n") + "\n")
            current = []
    return blocks


def self_contained(path):
    """A .gltf whose buffers are all inline (data: URIs), or a .glb, small enough to be a seed."""
    if path.stat().st_size > 65536:
        return False
    if path.suffix == ".glb":
        return True
    try:
        document = json.loads(path.read_text(encoding="utf-8"))
    except (UnicodeDecodeError, json.JSONDecodeError):
        return True  # broken on purpose: a good seed
    uris = [b.get("uri", "") for b in document.get("buffers", [])] + [i.get("uri", "") for i in document.get("images", [])]
    return all(u.startswith("data:") for u in uris if u)


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=pathlib.Path, required=True)
    parser.add_argument("--source", type=pathlib.Path, required=True, help="the repository")
    parser.add_argument("--captures", type=pathlib.Path, required=True, help="01_01.bvh, 01_03.bvh, Boxing_Toes.bvh")
    parser.add_argument("--gltf-models", type=pathlib.Path, required=True, help="assimp's glTF2 test models")
    parser.add_argument("--avatar", type=pathlib.Path, required=True, help="humanoid.gltf and humanoid.bin")
    parser.add_argument("--vrm-avatar", type=pathlib.Path, help="the avatar tools/make_test_vrm.py makes VRM files of")
    args = parser.parse_args()
    out, source = args.out, args.source

    characters = sorted((source / "src/io/characters").iterdir())
    test_data = sorted(p for p in (source / "tests/data").rglob("*") if p.is_file())
    bvh_files = [p for p in characters + test_data if p.suffix == ".bvh"]
    skel_files = [p for p in characters + test_data if p.suffix == ".skel"]

    for path in bvh_files:
        write(out, "bvh", path.name, path.read_bytes())
        write(out, "character", path.name, path.read_bytes())
    for path in sorted(args.captures.glob("*.bvh")):
        text = path.read_text(encoding="latin-1")
        write(out, "bvh", path.name, text.encode("latin-1"))  # whole: cut at -max_len when loaded
        for frames in (1, 10):
            trimmed = trim_bvh(text, frames).encode("latin-1")
            write(out, "bvh", "%s.%d_frames.bvh" % (path.stem, frames), trimmed)
            write(out, "character", "%s.%d_frames.bvh" % (path.stem, frames), trimmed)
    for path in skel_files:
        write(out, "skel", path.name, path.read_bytes())
        write(out, "character", path.name, path.read_bytes())

    for path in sorted(args.gltf_models.rglob("*")):
        if path.suffix in (".gltf", ".glb") and self_contained(path):
            write(out, "character", "%s_%s" % (path.parent.name, path.name), path.read_bytes())
    avatar = args.avatar / "humanoid.gltf"
    if avatar.exists():
        document = json.loads(avatar.read_text(encoding="utf-8"))
        skeleton, data = skeleton_only(document, buffer_bytes(document, args.avatar))
        write(out, "character", "castle_humanoid_skeleton.glb", glb(skeleton, data))
        skeleton["buffers"][0]["uri"] = "data:application/octet-stream;base64," + base64.b64encode(data).decode()
        write(out, "character", "castle_humanoid_skeleton.gltf", json.dumps(skeleton))
    # The project's own test characters (VRM avatars among them), repacked to their skeleton when large.
    for path in test_data:
        if path.suffix not in (".gltf", ".glb", ".vrm"):
            continue
        data = path.read_bytes()
        if len(data) > 65536 and data[:4] == b"glTF":
            document, binary = read_glb(data)
            data = glb(*skeleton_only(document, binary, 1))
        write(out, "character", "test_data_" + path.name, data)
    # The VRM test characters as tools/make_test_vrm.py makes them (the build makes them too, but not
    # in a place this script may rely on), without their clips and with the first: under -max_len.
    maker = source / "tools/make_test_vrm.py"
    if maker.exists() and args.vrm_avatar and args.vrm_avatar.exists():
        with tempfile.TemporaryDirectory() as scratch:
            subprocess.run([sys.executable, str(maker), str(args.vrm_avatar), scratch], check=True,
                           stdout=subprocess.DEVNULL)
            for path in sorted(pathlib.Path(scratch).glob("*.vrm")):
                document, binary = read_glb(path.read_bytes())
                for clips in (0, 1):
                    write(out, "character", "%s.%d_clips.vrm" % (path.stem, clips),
                          glb(*skeleton_only(document, binary, clips)))
        document = json.loads(args.vrm_avatar.read_text(encoding="utf-8"))
        write(out, "character", "fps_avatar_skeleton.glb",
              glb(*skeleton_only(document, buffer_bytes(document, args.vrm_avatar.parent), 1)))
    write(out, "character", "tiny_vrm0.vrm", tiny_vrm(0))
    write(out, "character", "tiny_vrm1.vrm", tiny_vrm(1))
    write(out, "character", "tiny_vrm1.glb", glb(json.loads(tiny_vrm(1)), b""))

    # FBX: the ASCII test rigs, assimp's test models under -max_len, and a curve the load limit refuses.
    for path in test_data:
        if path.suffix == ".fbx" and path.stat().st_size <= 131072:
            write(out, "fbx", path.name, path.read_bytes())
            if path.name == "pivots.fbx":
                write(out, "fbx", "pivots_huge_turn.fbx", path.read_bytes().replace(b"a: 10,40\n", b"a: 10,1e23\n"))
    fbx_models = args.captures.parent / "FBX"
    for path in sorted(fbx_models.glob("*")) if fbx_models.is_dir() else []:
        if path.is_file() and path.suffix.lower() == ".fbx" and path.stat().st_size <= 131072:
            write(out, "fbx", "assimp_" + path.name, path.read_bytes())

    # The documented example, as written (its character file does not exist, so it stops there), and
    # made to load: the optional parts chosen, the missing files left out, names that resolve.
    example = next((b for b in indented_blocks((source / "docs/server.md").read_text()) if "listen ingress" in b), "")
    write(out, "server_config", "docs_server_md.conf", example)
    loadable = (example.replace("[stream NAME] [skeleton FILE]", "stream performer")
                .replace("character hero characters/hero.skel\n", "")
                .replace(" map maps/hero.map", " preset cmu:unity")
                .replace("hero", "humanik").replace("192.168.1.", "127.0.0."))
    write(out, "server_config", "docs_server_md_loadable.conf", loadable)
    write(out, "server_config", "minimal.conf", "listen ingress [::1]:47800\nlisten subscribers 127.0.0.1:0\n")
    write(out, "server_config", "settings.conf",
          "stream_timeout_ms 250\r\nheartbeat_interval_ms 100\r\nsubscription_expiry_ms 300\r\n"
          "publish_every_frame on\r\nreceive_batch 1024\r\n\xef\xbb\xbf# comment\r\n")
    write(out, "server_config", "errors.conf", "destination 127.0.0.1:9 stream * character nobody\n")

    for path in test_data:
        if path.suffix == ".map":
            write(out, "joint_map", path.name, path.read_bytes())


if __name__ == "__main__":
    main()
