# SPDX-License-Identifier: MIT
"""`animera view --listen GROUP:PORT`: the viewer on a server's multicast destination. `animera serve`
with a destination onto humanik sent to a group on the loopback interface and a viewer of its own, fed
by `animera play` of a capture's first frame again and again (a pose that holds still); `animera view
--listen` joins the group as humanik. Each viewer's feed gives the same pose: the serve's as its humanik
target, the view's as its stream, every joint within 0.1 mm.

usage: view_group_test.py ANIMERA CAPTURE
"""
import math
import os
import shutil
import socket
import subprocess
import sys
import tempfile
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import ws_client  # noqa: E402
from browser_test import fail, read_line_matching, stop  # noqa: E402


def latest_pose(port, pick, seconds=30):
    """The joint positions of the figure `pick(frame)` names in the newest frame once its poses have come."""
    feed = ws_client.Socket("127.0.0.1", port, timeout=30)
    deadline = time.monotonic() + seconds
    while time.monotonic() < deadline:
        message = feed.message()
        if message.get("type") != "frame":
            continue
        figure = pick(message)
        if figure and figure["writes"] > 20:
            return figure["p"]
    fail(f"no poses on the viewer at port {port}")


def still_capture(capture, path):
    """The capture's first frame twice, played in a loop: a pose that holds still."""
    with open(capture) as f:
        text = f.read()
    head, motion = text.split("MOTION", 1)
    lines = [line for line in motion.strip().splitlines()]
    frame_time = next(line for line in lines if line.startswith("Frame Time"))
    first = lines[[i for i, line in enumerate(lines) if line.startswith("Frame Time")][0] + 1]
    with open(path, "w") as f:
        f.write(head + f"MOTION\nFrames: 2\n{frame_time}\n{first}\n{first}\n")


def main():
    animera, capture = sys.argv[1:3]
    processes, directory = [], tempfile.mkdtemp(prefix="animera-view-group-")
    try:
        still = os.path.join(directory, "still.bvh")
        still_capture(capture, still)
        free = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        free.bind(("127.0.0.1", 0))
        group = f"239.255.42.{os.getpid() % 200 + 1}:{free.getsockname()[1]}"
        free.close()
        config = os.path.join(directory, "group.conf")
        with open(config, "w") as f:
            f.write(f"destination {group} stream mocap character humanik interface lo\n")
        serve = subprocess.Popen([animera, "serve", "--config", config, "--viewer", "127.0.0.1:0", "--ingress", "127.0.0.1:0",
                                  "--subscribers", "127.0.0.1:0", "--no-display"], stdout=subprocess.PIPE, text=True)
        processes.append(serve)
        lines = []
        ingress = read_line_matching(serve, r"ingress (127\.0\.0\.1:\d+)", lines).group(1)
        serve_viewer = int(read_line_matching(serve, r"viewer http://127\.0\.0\.1:(\d+)/", lines).group(1))
        processes.append(subprocess.Popen([animera, "play", still, "--to", ingress, "--stream", "mocap", "--loop", "--quiet"]))
        view = subprocess.Popen([animera, "view", "--listen", group, "--stream", "mocap", "--character", "humanik", "--interface", "lo",
                                 "--viewer", "127.0.0.1:0", "--seconds", "60"], stdout=subprocess.PIPE, text=True)
        processes.append(view)
        view_viewer = int(read_line_matching(view, r"at http://127\.0\.0\.1:(\d+)/", []).group(1))

        sent = latest_pose(serve_viewer, lambda m: next(iter(m["targets"]), None))
        shown = latest_pose(view_viewer, lambda m: next((s for s in m["streams"] if s["name"] == "mocap"), None))
        if len(sent) != len(shown) or len(sent) != 3 * 22:
            fail(f"{len(sent) // 3} joints sent, {len(shown) // 3} shown (humanik has 22)")
        worst = max(math.dist(sent[i:i + 3], shown[i:i + 3]) for i in range(0, len(sent), 3))
        print(f"the group's pose as shown: every joint within {worst * 1000:.4f} mm of the server's own view of it")
        if worst > 1e-4:
            fail(f"a joint {worst * 1000:.3f} mm from where the server's viewer shows it")
        print("PASS")
        return 0
    finally:
        stop(processes)
        shutil.rmtree(directory, ignore_errors=True)


if __name__ == "__main__":
    sys.exit(main())
