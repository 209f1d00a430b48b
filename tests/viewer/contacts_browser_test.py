# SPDX-License-Identifier: MIT
"""Planted feet in a real browser: `animera serve --viewer` with a configuration that sends a walking
capture to HumanIK twice, once with contacts off and once on (two destinations), loaded in headless
Chromium (browser_test.py's DevTools driver). The test asserts that both figures stand side by side,
each labelled with whether its output has contacts on, that a disc marks a planted foot of the one with
contacts on, under that foot, and that the one with contacts off has none. It saves a screenshot.

usage: contacts_browser_test.py ANIMERA CAPTURE OUT_DIR; exit 77 (skipped) only when Chromium is not installed.
"""
import base64
import json
import math
import os
import shutil
import socket
import subprocess
import sys
import tempfile

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from browser_test import fail, fail_on_console_problems, find_chromium, open_page, read_line_matching, stop, wait_for  # noqa: E402

# Metres, world: how far a planted foot's disc may be from the line between its ankle and toe, across the
# floor (the foot is held on its lock, so only a goal out of the leg's reach moves it off).
UNDER_FOOT = 0.03


def across_floor_to_segment(point, a, b):
    """The horizontal (x, z) distance from `point` to the segment a-b."""
    px, pz, ax, az, bx, bz = point[0], point[2], a[0], a[2], b[0], b[2]
    dx, dz = bx - ax, bz - az
    length2 = dx * dx + dz * dz
    t = 0.0 if length2 == 0 else max(0.0, min(1.0, ((px - ax) * dx + (pz - az) * dz) / length2))
    return math.hypot(px - (ax + t * dx), pz - (az + t * dz))


def main():
    animera, capture, out_dir = sys.argv[1:4]
    chromium = find_chromium()
    os.makedirs(out_dir, exist_ok=True)
    processes = []
    profile = tempfile.mkdtemp(prefix="animera-chromium-")
    try:
        sink = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        sink.bind(("127.0.0.1", 0))
        port = sink.getsockname()[1]
        config = os.path.join(profile, "side_by_side.conf")
        with open(config, "w") as f:
            f.write(f"destination 127.0.0.1:{port} stream mocap character humanik\n"
                    f"destination 127.0.0.1:{port} stream mocap character humanik contacts on\n")
        serve = subprocess.Popen([animera, "serve", "--config", config, "--viewer", "127.0.0.1:0", "--ingress", "127.0.0.1:0",
                                  "--subscribers", "127.0.0.1:0", "--no-display"], stdout=subprocess.PIPE, text=True)
        processes.append(serve)
        lines = []
        ingress = read_line_matching(serve, r"ingress (127\.0\.0\.1:\d+)", lines).group(1)
        viewer_port = int(read_line_matching(serve, r"viewer http://127\.0\.0\.1:(\d+)/", lines).group(1))
        processes.append(subprocess.Popen([animera, "play", capture, "--to", ingress, "--stream", "mocap", "--loop", "--quiet"]))
        page = open_page(chromium, profile, processes, f"http://127.0.0.1:{viewer_port}/")

        def contacts():
            state = page.evaluate("window.animeraViewer && window.animeraViewer.Contacts ? window.animeraViewer.Contacts() : null")
            return state if state and len(state["labels"]) == 2 and all(l["x"] is not None for l in state["labels"]) else None
        state = wait_for("two labelled targets", contacts)
        labels = sorted(state["labels"], key=lambda l: l["x"])
        texts = sorted(l["text"] for l in labels)
        if texts != ["humanik: contacts off", "humanik: contacts on"]:
            fail(f"labels: {texts}")
        offsets = page.evaluate('document.getElementById("canvas-status").dataset.offsets').split(",")
        if len(offsets) != 3 or len(set(offsets)) != 3 or labels[0]["x"] >= labels[1]["x"] - 20:
            fail(f"not side by side: figures at {offsets}, labels at {labels}")
        on = next(l["id"] for l in labels if l["text"].endswith("on"))
        listed = page.evaluate('Array.from(document.querySelectorAll("#target-list li")).map((li) => [li.dataset.id, li.textContent])')
        if [i for i, text in listed if text.endswith(", contacts on")] != [on]:
            fail(f"the target list: {listed}")
        if {m["id"] for m in state["markers"]} != {on}:
            fail(f"markers {state['markers']} belong to other targets than {on}")
        print("side by side:", json.dumps(labels))

        # A planted foot's disc, under that foot; the capture walks, so one comes within seconds.
        def planted_under_foot():
            for m in contacts()["markers"]:
                if m["visible"] and len(m["joints"]) == 2:
                    gap = across_floor_to_segment(m["at"], m["joints"][0], m["joints"][1])
                    lowest = min(j[1] for j in m["joints"])
                    if gap < UNDER_FOOT and abs(m["at"][1] - lowest) < 1e-3:
                        return dict(m, gap=gap)
            return None
        marker = wait_for("a disc under a planted foot", planted_under_foot)
        print(f"marker: the {marker['side']} foot, {100 * marker['gap']:.2f} cm across the floor from its foot")

        shot = page.call("Page.captureScreenshot", format="png")
        path = os.path.join(out_dir, "contacts_screenshot.png")
        with open(path, "wb") as f:
            f.write(base64.b64decode(shot["data"]))
        print("screenshot:", path)

        fail_on_console_problems(page)
        print("PASS")
        return 0
    finally:
        stop(processes)
        shutil.rmtree(profile, ignore_errors=True)


if __name__ == "__main__":
    sys.exit(main())
