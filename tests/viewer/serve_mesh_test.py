# SPDX-License-Identifier: MIT
"""A configuration's glTF character drawn as its mesh: `animera serve --config` with castle-game-engine-doc's
avatar.gltf as `character avatar FILE` and the test's FBX avatar as `character fbx_avatar FILE`, each a
destination of the stream `animera play` feeds with the avatar's walk. Headless Chromium loads the
viewer's page: the glTF character is drawn as its skinned mesh, its vertices following the live pose,
its pixels filling its screen box (mesh_checks.py); the FBX one, which three.js's GLTFLoader cannot read,
with a volume along each bone. The viewer serves the glTF file under the character's name and refuses
every other path: the FBX character's, a name the configuration does not give, the file's own name, a
path out of /characters/. castle-game-engine-doc's soldier1.gltf, whose buffer is a file beside it
(soldier1.bin), is drawn as its mesh too: the viewer serves the files its buffers and images name, and
only those, under /characters/soldier1/ (skipped when the soldier is not installed).

usage: serve_mesh_test.py ANIMERA OUT_DIR; exit 77 (skipped) when Chromium or the avatar is not installed.
"""
import os
import shutil
import socket
import subprocess
import sys
import tempfile
import urllib.error
import urllib.request

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from browser_test import fail, fail_on_console_problems, open_page, read_line_matching, stop, wait_for  # noqa: E402
from mesh_checks import (AVATAR, check_mesh_drawn_in_its_box, check_mesh_the_size_of_its_skeleton,  # noqa: E402
                         check_skinning_follows_the_pose, chromium_and_avatar, show_target, wait_for_mesh)

SOLDIER = "/usr/share/doc/castle-game-engine-doc/examples/third_person_navigation/data/enemy/soldier1.gltf"
FBX_AVATAR = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "data", "characters", "avatar.fbx")


def status_of(url):
    """The HTTP status of a GET of `url`, and the body when it is 200."""
    try:
        with urllib.request.urlopen(url, timeout=10) as r:
            return r.status, r.read()
    except urllib.error.HTTPError as e:
        return e.code, b""


def main():
    animera, out_dir = sys.argv[1:3]
    chromium = chromium_and_avatar()
    os.makedirs(out_dir, exist_ok=True)
    processes, profile, directory = [], None, tempfile.mkdtemp(prefix="animera-serve-mesh-")
    try:
        sink = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)  # the destinations' address; nobody reads it
        sink.bind(("127.0.0.1", 0))
        config = os.path.join(directory, "meshes.conf")
        soldier = os.path.exists(SOLDIER)
        with open(config, "w") as f:
            f.write(f"character avatar {AVATAR}\ncharacter fbx_avatar {os.path.abspath(FBX_AVATAR)}\n"
                    f"destination 127.0.0.1:{sink.getsockname()[1]} stream mocap character avatar\n"
                    f"destination 127.0.0.1:{sink.getsockname()[1]} stream mocap character fbx_avatar\n")
            if soldier:
                f.write(f"character soldier1 {SOLDIER}\ndestination 127.0.0.1:{sink.getsockname()[1]} stream mocap character soldier1\n")
        serve = subprocess.Popen([animera, "serve", "--config", config, "--viewer", "127.0.0.1:0", "--ingress", "127.0.0.1:0",
                                  "--subscribers", "127.0.0.1:0", "--no-display"], stdout=subprocess.PIPE, text=True)
        processes.append(serve)
        lines = []
        ingress = read_line_matching(serve, r"ingress (127\.0\.0\.1:\d+)", lines).group(1)
        viewer = read_line_matching(serve, r"viewer (http://127\.0\.0\.1:\d+)/", lines).group(1)
        processes.append(subprocess.Popen([animera, "play", AVATAR, "--clip", "walk", "--to", ingress, "--stream", "mocap",
                                           "--loop", "--quiet"]))

        # The glTF file, by the character's name, and nothing else.
        status, body = status_of(viewer + "/characters/avatar")
        with open(AVATAR, "rb") as f:
            if status != 200 or body != f.read():
                fail(f"/characters/avatar: status {status}, {len(body)} bytes, not the file's")
        for path in ["/characters/fbx_avatar", "/characters/nobody", "/characters/avatar.gltf", "/characters/../meshes.conf",
                     "/characters/%2e%2e%2fmeshes.conf", "/characters/" + AVATAR, "/streams/mocap", "/" + config]:
            status, _ = status_of(viewer + path)
            if status != 404:
                fail(f"{path}: status {status}, not refused")

        # The soldier's buffer, the one file beside it its glTF names, under its name; nothing else there.
        if soldier:
            status, body = status_of(viewer + "/characters/soldier1/soldier1.bin")
            with open(os.path.join(os.path.dirname(SOLDIER), "soldier1.bin"), "rb") as f:
                if status != 200 or body != f.read():
                    fail(f"/characters/soldier1/soldier1.bin: status {status}, {len(body)} bytes, not the file's")
            for path in ["/characters/soldier1/../soldier1.gltf", "/characters/soldier1/%2e%2e/soldier1.gltf",
                         "/characters/soldier1/other.bin", "/characters/soldier1/soldier1.blend", "/characters/soldier1/soldier1.gltf",
                         "/characters/soldier1/", "/characters/soldier1/soldier1.bin/x", "/characters/avatar/soldier1.bin",
                         "/characters/soldier1.bin", "/characters/soldier1/%2fetc%2fpasswd", "/streams/mocap/soldier1.bin"]:
                status, _ = status_of(viewer + path)
                if status != 404:
                    fail(f"{path}: status {status}, not refused")

        profile = tempfile.mkdtemp(prefix="animera-chromium-")
        page = open_page(chromium, profile, processes, viewer + "/", window="1280,900")

        # The glTF character alone, drawn as its mesh, its skinned vertices following the live pose.
        show_target(page, "avatar")
        first = wait_for_mesh(page)
        check_skinning_follows_the_pose(page, len(first["skins"]))
        check_mesh_drawn_in_its_box(page, os.path.join(out_dir, "serve_mesh_screenshot.png"))
        check_mesh_the_size_of_its_skeleton(page)

        # The soldier, its buffer read from beside it, drawn as its mesh, at the scale its armature
        # node gives its bones (0.525).
        if soldier:
            show_target(page, "soldier1")
            wait_for_mesh(page)
            check_mesh_drawn_in_its_box(page, os.path.join(out_dir, "serve_mesh_soldier_screenshot.png"))
            check_mesh_the_size_of_its_skeleton(page)
        else:
            print("soldier1.gltf not installed: its case skipped")

        # The FBX character with its bone volumes: no mesh of a target shown.
        show_target(page, "fbx_avatar")
        drawn = wait_for("the FBX character drawn", lambda: [d for d in page.evaluate("window.animeraViewer.Figures()") or []
                                                             if "fbx_avatar" in d["label"]])
        if drawn[0]["volumes"] == 0 or page.evaluate("window.animeraViewer.Mesh(0, 0)") is not None:
            fail(f"the FBX character: {drawn}, mesh {page.evaluate('window.animeraViewer.Mesh(0, 0)')}")
        print(f"fbx_avatar: {drawn[0]['volumes']} bone volumes")

        fail_on_console_problems(page)
        print("PASS")
        return 0
    finally:
        stop(processes)
        if profile:
            shutil.rmtree(profile, ignore_errors=True)
        shutil.rmtree(directory, ignore_errors=True)


if __name__ == "__main__":
    sys.exit(main())
