# SPDX-License-Identifier: MIT
"""A character drawn as its own mesh: `animera view` plays castle-game-engine-doc's avatar.gltf (its
walk clip) onto the same avatar as a target; headless Chromium loads the page, which draws the target
as its skinned mesh from the file the viewer serves. The test counts the mesh's pixels in the
character's screen box, and checks that skinned vertices are where the live pose puts them: three.js's
own skinning of the posed bones against the joint transforms of the frame (times the file's inverse
bind matrices), at two moments between which they moved (mesh_checks.py). Then the bones show over the
mesh on demand.

usage: mesh_test.py ANIMERA OUT_DIR; exit 77 (skipped) when Chromium or the avatar is not installed.
"""
import os
import re
import shutil
import subprocess
import sys
import tempfile

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from browser_test import fail, fail_on_console_problems, open_page, stop, wait_for  # noqa: E402
from mesh_checks import (AVATAR, check_mesh_drawn_in_its_box, check_mesh_the_size_of_its_skeleton,  # noqa: E402
                         check_skinning_follows_the_pose, chromium_and_avatar, show_target, wait_for_mesh)


def main():
    animera, out_dir = sys.argv[1:3]
    chromium = chromium_and_avatar()
    os.makedirs(out_dir, exist_ok=True)
    processes, profile = [], None
    try:
        view = subprocess.Popen([animera, "view", AVATAR, "--clip", "walk", "--targets", AVATAR, "--viewer", "127.0.0.1:0", "--seconds", "300"],
                                stdout=subprocess.PIPE, text=True)
        processes.append(view)
        port = int(re.search(r"at http://127\.0\.0\.1:(\d+)/", view.stdout.readline()).group(1))
        profile = tempfile.mkdtemp(prefix="animera-chromium-")
        page = open_page(chromium, profile, processes, f"http://127.0.0.1:{port}/", window="1280,900")

        # The target alone, drawn from its file, its skinned vertices following the live pose.
        show_target(page, "avatar")
        first = wait_for_mesh(page)
        check_skinning_follows_the_pose(page, len(first["skins"]))
        check_mesh_drawn_in_its_box(page, os.path.join(out_dir, "mesh_screenshot.png"))
        check_mesh_the_size_of_its_skeleton(page)

        # The source actor, played from the same file, is drawn as its mesh too.
        actor = wait_for("the actor's mesh to load", lambda: (lambda m: m if m and m.get("loaded") else None)(
            page.evaluate('window.animeraViewer.Mesh(0, 0, "s")')))
        if actor["failure"] or actor["skeleton"]:
            fail(f"the actor's mesh: {actor}")

        # The bones over the mesh, on demand.
        page.evaluate("""(() => { const e = document.getElementById("bones-toggle"); e.checked = true;
          e.dispatchEvent(new Event("change")); return true; })()""")
        if not page.evaluate("window.animeraViewer.Mesh(0, 0)")["skeleton"]:
            fail("the bones-over-the-mesh toggle showed no bones")

        fail_on_console_problems(page)
        print("PASS")
        return 0
    finally:
        stop(processes)
        if profile:
            shutil.rmtree(profile, ignore_errors=True)


if __name__ == "__main__":
    sys.exit(main())
