# SPDX-License-Identifier: MIT
"""What the mesh tests check on a page that draws a character from its file (page/mesh.js), shared by
mesh_test.py (`animera view`) and serve_mesh_test.py (`animera serve --config`): the target shown alone,
its mesh loaded with no bone volumes, skinned vertices where the live pose puts them and following it,
the mesh's pixels in the character's screen box, and the mesh the size of its skeleton.
"""
import base64
import math
import os
import shutil
import sys
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from browser_test import fail, png_pixels_differing, wait_for  # noqa: E402

# castle-game-engine-doc's avatar: a glTF with its buffers inside, three skinned meshes and a walk clip.
AVATAR = "/usr/share/doc/castle-game-engine-doc/examples/third_person_navigation/data/avatar/avatar.gltf"
VERTICES = [0, 100, 200, 300, 400, 500, 600, 700, 800, 900]


def chromium_and_avatar():
    """Chromium's path; exits 77 (skipped) when it or the avatar is not installed."""
    chromium = shutil.which("chromium") or shutil.which("chromium-browser")
    if not chromium or not os.path.exists(AVATAR):
        print("SKIP: chromium or castle-game-engine-doc is not installed (tools/setup.sh installs them)")
        sys.exit(77)
    return chromium


def show_target(page, character):
    """Picks the target whose character is `character` (the configuration's name) alone; its id."""
    target = wait_for(f"the target {character} listed", lambda: page.evaluate(
        f'(() => {{ const li = [...document.querySelectorAll("#target-list li")].find((x) => x.dataset.character === "{character}");'
        " return li ? li.dataset.id : null; })()"))
    page.evaluate(f"""(() => {{ const e = document.getElementById("target-select"); e.value = "{target}";
      e.dispatchEvent(new Event("change")); return true; }})()""")
    return target


def wait_for_mesh(page, kind="t"):
    """The first shown figure of `kind` ("t" targets, "s" sources) drawn from its file, once its mesh
    has loaded and the live pose reached it; fails if it is drawn with its bones or bone volumes."""
    mesh = wait_for("the mesh to load", lambda: (lambda m: m if m and m.get("loaded") and "three" in m else None)(
        page.evaluate(f'window.animeraViewer.Mesh(0, 0, "{kind}")')))
    volumes = [d["volumes"] for d in page.evaluate("window.animeraViewer.Figures()") if d["label"] == mesh["label"]]
    if mesh["failure"] or mesh["skeleton"] or volumes != [0]:
        fail(f"mesh: {mesh}, bone volumes {volumes}")
    return mesh


def check_skinning_follows_the_pose(page, skins, seconds=20.0):
    """Vertices of each skinned mesh where three.js's skinning puts them and where the frame's joint
    transforms (times the file's inverse bind matrices) do, within 1 mm, at a first moment and at
    later ones until they have moved at least 1 cm (within `seconds`). A looping clip comes back to
    the first pose once a period (the avatar's walk every 0.6 s), so one fixed interval can land on
    it (reading the vertices takes seconds, longer under load); each wait is 0.15 s longer than the
    last, so the reads cannot all land on it. Returns (worst distance, largest move) in metres."""
    def vertices():
        return [m for s in range(skins) for v in VERTICES
                for m in [page.evaluate(f"window.animeraViewer.Mesh({s}, {v})")] if "three" in m]

    def farthest(ms):
        worst = 0.0
        for m in ms:
            if m["unmapped"]:
                fail(f"a vertex weighted to a bone no joint names: {m}")
            worst = max(worst, math.dist(m["three"], m["live"]))
        return worst
    before = vertices()
    if not before:
        fail("read no skinned vertices")
    worst, moved, started, wait = farthest(before), 0.0, time.monotonic(), 0.0
    while moved < 0.01 and time.monotonic() - started < seconds:
        wait += 0.15
        time.sleep(wait)
        after = vertices()
        if len(after) != len(before):
            fail(f"read {len(before)} and then {len(after)} skinned vertices")
        worst = max(worst, farthest(after))
        moved = max(moved, max(math.dist(a["three"], b["three"]) for a, b in zip(before, after)))
    if worst > 1e-3 or moved < 0.01:
        fail(f"skinned vertices {worst * 1000:.3f} mm from the live pose's, moving at most {moved * 1000:.1f} mm in {seconds} s")
    print(f"skinned vertices: within {worst * 1e6:.1f} um of the live pose's; moved up to {moved * 100:.1f} cm"
          f" in {time.monotonic() - started:.2f} s")
    return worst, moved


def check_mesh_drawn_in_its_box(page, screenshot_path, least=0.15):
    """At least `least` of the character's screen box (its joints' extent) drawn; saves the whole page."""
    x0, y0, x1, y1 = page.evaluate("window.animeraViewer.Mesh(0, 0)")["box"]
    shot = page.call("Page.captureScreenshot", format="png", clip={"x": x0, "y": y0, "width": max(x1 - x0, 1), "height": max(y1 - y0, 1), "scale": 1})
    differing, width, height = png_pixels_differing(base64.b64decode(shot["data"]))
    share = differing / max(width * height, 1)
    print(f"mesh pixels: {differing} of {width}x{height} in the character's box ({share:.0%})")
    if share < least:
        fail("the mesh is hardly drawn in its box")
    full = page.call("Page.captureScreenshot", format="png")
    with open(screenshot_path, "wb") as f:
        f.write(base64.b64decode(full["data"]))
    return share


def check_mesh_the_size_of_its_skeleton(page, least=0.8, most=1.6):
    """The skinned vertices' screen height (every 40th vertex of each skinned mesh, as three.js skins
    them) against the character's joints' (its box): a mesh lies around its bones, from the soles to
    above the head joint, so taller, never twice the height (the avatar 1.08 to 1.16; soldier1, whose
    helmet rises far above its head joint, 1.46, and 2.02 when its armature node's scale was lost).
    Returns the ratio."""
    first = page.evaluate("window.animeraViewer.Mesh(0, 0)")
    ys = [m["three_screen"][1] for s, count in enumerate(first["skins"]) for v in range(0, count, 40)
          for m in [page.evaluate(f"window.animeraViewer.Mesh({s}, {v})")] if m and "three_screen" in m]
    x0, y0, x1, y1 = first["box"]
    ratio = (max(ys) - min(ys)) / max(y1 - y0, 1)
    print(f"mesh height {max(ys) - min(ys):.0f} px against its joints' {y1 - y0:.0f} px ({ratio:.2f})")
    if not least <= ratio <= most:
        fail(f"the mesh is {ratio:.2f} times its skeleton's height on screen")
    return ratio
