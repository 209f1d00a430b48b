# SPDX-License-Identifier: MIT
"""A character drawn as its own mesh: `animera view` plays castle-game-engine-doc's avatar.gltf (its
walk clip) onto the same avatar as a target; headless Chromium loads the page, which draws the target
as its skinned mesh from the file the viewer serves. The test counts the mesh's pixels in the
character's screen box, and checks that skinned vertices are where the live pose puts them: three.js's
own skinning of the posed bones against the joint transforms of the frame (times the file's inverse
bind matrices), at two moments between which they moved. Then the bones show over the mesh on demand.

usage: mesh_test.py ANIMERA OUT_DIR; exit 77 (skipped) when Chromium or the avatar is not installed.
"""
import base64
import math
import os
import re
import shutil
import subprocess
import sys
import tempfile
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from browser_test import fail, fail_on_console_problems, open_page, png_pixels_differing, stop, wait_for  # noqa: E402

AVATAR = "/usr/share/doc/castle-game-engine-doc/examples/third_person_navigation/data/avatar/avatar.gltf"
VERTICES = [0, 100, 200, 300, 400, 500, 600, 700, 800, 900]


def main():
    animera, out_dir = sys.argv[1:3]
    chromium = shutil.which("chromium") or shutil.which("chromium-browser")
    if not chromium or not os.path.exists(AVATAR):
        print("SKIP: chromium or castle-game-engine-doc is not installed (tools/setup.sh installs them)")
        return 77
    os.makedirs(out_dir, exist_ok=True)
    processes, profile = [], None
    try:
        view = subprocess.Popen([animera, "view", AVATAR, "--clip", "walk", "--targets", AVATAR, "--viewer", "127.0.0.1:0", "--seconds", "300"],
                                stdout=subprocess.PIPE, text=True)
        processes.append(view)
        port = int(re.search(r"at http://127\.0\.0\.1:(\d+)/", view.stdout.readline()).group(1))
        profile = tempfile.mkdtemp(prefix="animera-chromium-")
        page = open_page(chromium, profile, processes, f"http://127.0.0.1:{port}/", window="1280,900")

        # The target alone, drawn from its file.
        target = wait_for("the target listed", lambda: page.evaluate(
            '(() => { const li = document.querySelector("#target-list li"); return li ? li.dataset.id : null; })()'))
        page.evaluate(f"""(() => {{ const e = document.getElementById("target-select"); e.value = "{target}";
          e.dispatchEvent(new Event("change")); return true; }})()""")
        first = wait_for("the avatar's mesh to load", lambda: (lambda m: m if m and m.get("loaded") and "three" in m else None)(
            page.evaluate("window.animeraViewer.Mesh(0, 0)")))
        volumes = [d["volumes"] for d in page.evaluate("window.animeraViewer.Figures()") if d["label"] == first["label"]]
        if first["failure"] or first["skeleton"] or volumes != [0]:
            fail(f"mesh: {first}, bone volumes {volumes}")

        # Skinned vertices where the live pose puts them, and following it.
        # Of each skinned mesh (the avatar has three: its body, its limbs' sticks, its joints' balls).
        def vertices():
            return [m for s in range(len(first["skins"])) for v in VERTICES
                    for m in [page.evaluate(f"window.animeraViewer.Mesh({s}, {v})")] if "three" in m]
        before = vertices()
        time.sleep(1.0)
        after = vertices()
        worst, moved = 0.0, 0.0
        for a, b in zip(before, after):
            for m in (a, b):
                if m["unmapped"]:
                    fail(f"a vertex weighted to a bone no joint names: {m}")
                worst = max(worst, math.dist(m["three"], m["live"]))
            moved = max(moved, math.dist(a["three"], b["three"]))
        if worst > 1e-3 or moved < 0.01:
            fail(f"skinned vertices {worst * 1000:.3f} mm from the live pose's, moving at most {moved * 1000:.1f} mm in 1 s")
        print(f"skinned vertices: within {worst * 1e6:.1f} um of the live pose's; moved up to {moved * 100:.1f} cm in 1 s")

        # The mesh's pixels in the character's screen box (its joints' extent, from the feet to the neck).
        box = page.evaluate("window.animeraViewer.Mesh(0, 0)")["box"]
        x0, y0, x1, y1 = box
        shot = page.call("Page.captureScreenshot", format="png", clip={"x": x0, "y": y0, "width": max(x1 - x0, 1), "height": max(y1 - y0, 1), "scale": 1})
        differing, width, height = png_pixels_differing(base64.b64decode(shot["data"]))
        share = differing / max(width * height, 1)
        print(f"mesh pixels: {differing} of {width}x{height} in the character's box ({share:.0%})")
        if share < 0.15:
            fail("the mesh is hardly drawn in its box")
        full = page.call("Page.captureScreenshot", format="png")
        with open(os.path.join(out_dir, "mesh_screenshot.png"), "wb") as f:
            f.write(base64.b64decode(full["data"]))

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
