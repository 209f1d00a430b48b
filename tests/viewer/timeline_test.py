# SPDX-License-Identifier: MIT
"""The timeline of `animera view`: headless Chromium loads the page of `animera view` playing CMU 01_01,
and the test drives the timeline as a user would (the pause button, the slider, the arrow keys, the
step and loop buttons, the speed) and reads back what the page was sent: at each frame N it scrubs to,
the source's world rotations in the page's last frame message equal the file's frame N, computed here
from the BVH text itself, and HumanIK's equal those `animera retarget` writes for frame N (within 0.01
degrees, either sign of each quaternion). The console stays clean.
It saves a screenshot of the page with its timeline.

usage: timeline_test.py ANIMERA CAPTURE OUT_DIR; exit 77 (skipped) only when Chromium is not installed.
"""
import base64
import math
import os
import re
import subprocess
import sys
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from browser_test import fail, fail_on_console_problems, find_chromium, open_page, processes_and_profile, wait_for  # noqa: E402

TOLERANCE_DEGREES = 0.01


# --- The oracle: a BVH's world rotations, from its text ----------------------------------------------

def multiply(a, b):
    aw, ax, ay, az = a
    bw, bx, by, bz = b
    return (aw * bw - ax * bx - ay * by - az * bz, aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx, aw * bz + ax * by - ay * bx + az * bw)


def about(axis, degrees):
    h = math.radians(degrees) / 2
    v = [0.0, 0.0, 0.0]
    v["XYZ".index(axis)] = math.sin(h)
    return (math.cos(h), *v)


def read_bvh(path):
    """The joints (name, parent index, rotation channel axes in order) and each frame's channel values."""
    words = open(path).read().split()
    joints, stack, channels, i = [], [], [], 0
    while words[i] != "MOTION":
        w = words[i]
        if w in ("ROOT", "JOINT"):
            joints.append([words[i + 1], stack[-1] if stack else -1, []])
            pending = len(joints) - 1
            i += 2
        elif w == "End":
            pending = None
            i += 2
        elif w == "{":
            stack.append(pending)
            i += 1
        elif w == "}":
            stack.pop()
            i += 1
        elif w == "CHANNELS":
            n = int(words[i + 1])
            for c in words[i + 2:i + 2 + n]:
                channels.append((stack[-1], c))
                if c.endswith("rotation"):
                    joints[stack[-1]][2].append(c[0])
            i += 2 + n
        else:
            i += 1
    frames = int(words[words.index("Frames:") + 1])
    at = words.index("Time:") + 2
    values = [float(v) for v in words[at:at + frames * len(channels)]]
    return joints, channels, [values[f * len(channels):(f + 1) * len(channels)] for f in range(frames)]


def world_rotations(bvh, frame):
    """Each joint's world rotation (w, x, y, z) at `frame`: the channels' rotations in their order, under the parent's."""
    joints, channels, frames = bvh
    local = [(1.0, 0.0, 0.0, 0.0)] * len(joints)
    for (joint, channel), value in zip(channels, frames[frame]):
        if channel.endswith("rotation"):
            local[joint] = multiply(local[joint], about(channel[0], value))
    world = []
    for j, (_, parent, _) in enumerate(joints):
        world.append(local[j] if parent < 0 else multiply(world[parent], local[j]))
    return {joints[j][0]: world[j] for j in range(len(joints))}


def read_retarget_csv(path, frames):
    """Of `animera retarget`'s CSV, each joint's local rotation (w, x, y, z) in each of `frames`."""
    out = {f: {} for f in frames}
    with open(path) as f:
        next(f)
        for line in f:
            frame, joint, qx, qy, qz, qw = line.split(",")[:6]
            if int(frame) in out:
                out[int(frame)][joint] = (float(qw), float(qx), float(qy), float(qz))
    return out


def matrix(q):
    w, x, y, z = q
    n = math.sqrt(w * w + x * x + y * y + z * z)
    w, x, y, z = w / n, x / n, y / n, z / n
    return [[1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
            [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
            [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]]


def product(a, b):
    return [[sum(a[i][k] * b[k][j] for k in range(3)) for j in range(3)] for i in range(3)]


def transposed(a):
    return [list(r) for r in zip(*a)]


def target_display_rotations(local, joints, parents, basis):
    """Each target joint's world rotation in the display frame, as a matrix: its locals under its parents',
    carried into the display frame by the skeleton's basis (B W Bᵀ)."""
    b = transposed(basis)  # the basis vectors as columns
    world = []
    for j, name in enumerate(joints):
        m = matrix(local[name])
        world.append(m if parents[j] < 0 else product(world[parents[j]], m))
    return [product(product(b, w), transposed(b)) for w in world]


def matrix_angle_degrees(a, b):
    trace = sum(product(transposed(a), b)[i][i] for i in range(3))
    return math.degrees(math.acos(max(-1.0, min(1.0, (trace - 1) / 2))))


def angle_degrees(a, b):
    dot = abs(sum(x * y for x, y in zip(a, b))) / math.sqrt(sum(x * x for x in a) * sum(y * y for y in b))
    return math.degrees(2 * math.acos(min(1.0, dot)))


# --- The page ----------------------------------------------------------------------------------------

TIMELINE = """(() => { const e = document.getElementById("timeline"); return e.hidden ? null : Object.assign({}, e.dataset); })()"""
# The source stream's rotations (x, y, z, w per joint, one flat list) in the last frame message.
SOURCE_POSE = """(() => { const f = window.animeraViewer.LastFrame();
  return f && f.streams.length && f.targets.length ? { q: f.streams[0].q, writes: f.streams[0].writes, target: f.targets[0].q } : null; })()"""


def main():
    animera, capture, out_dir = sys.argv[1:4]
    chromium = find_chromium()
    os.makedirs(out_dir, exist_ok=True)
    bvh = read_bvh(capture)
    checked = (100, 1234, len(bvh[2]) - 1, 0, 2000, 2001, 500, 540, 1500)
    # The target's oracle: the offline retarget of the same file onto the same character.
    offline = os.path.join(out_dir, "timeline_humanik.csv")
    subprocess.run([animera, "retarget", "--source", capture, "--target", "humanik", "--out", offline, "--quiet"], check=True)
    retargeted = read_retarget_csv(offline, checked)
    with processes_and_profile() as (processes, profile):
        view = subprocess.Popen([animera, "view", capture, "--viewer", "127.0.0.1:0", "--seconds", "400"], stdout=subprocess.PIPE, text=True)
        processes.append(view)
        port = int(re.search(r"at http://127\.0\.0\.1:(\d+)/", view.stdout.readline()).group(1))
        page = open_page(chromium, profile, processes, f"http://127.0.0.1:{port}/", window="1280,900")

        bar = wait_for("the timeline to show", lambda: page.evaluate(TIMELINE))
        frames = int(bar["frames"])
        if frames != len(bvh[2]):
            fail(f"the timeline has {frames} frames, the file {len(bvh[2])}")
        joints = wait_for("the stream's joints", lambda: page.evaluate(
            "(() => { const s = window.animeraViewer.Scene(); return s && s.streams.length ? s.streams[0].joints : null; })()"))
        missing = [j[0] for j in bvh[0] if j[0] not in joints]
        if missing:
            fail(f"the stream lacks the file's joints {missing}")
        target = page.evaluate("window.animeraViewer.Scene().targets[0]")
        target_rotations = {n: target_display_rotations(retargeted[n], target["joints"], target["parents"], target["basis"]) for n in checked}
        playing = [int(wait_for("the player to move on", lambda: page.evaluate(TIMELINE))["frame"])]
        playing.append(int(wait_for("the player to move on", lambda: (lambda t: t if int(t["frame"]) != playing[0] else None)(page.evaluate(TIMELINE)))["frame"]))
        print(f"playing: frames {playing[0]} then {playing[1]} of {frames}")

        # Pause: the frame holds, and the held pose goes on arriving (the stream does not time out).
        page.evaluate('document.getElementById("timeline-play").click()')
        paused = wait_for("the player to pause", lambda: (lambda t: t if t["playing"] == "no" else None)(page.evaluate(TIMELINE)))
        writes = page.evaluate(SOURCE_POSE)["writes"]
        time.sleep(2.0)
        held = page.evaluate(TIMELINE)
        later = page.evaluate(SOURCE_POSE)
        if held["frame"] != paused["frame"] or later["writes"] <= writes + 60:
            fail(f"paused at {paused['frame']}, then at {held['frame']}, with {later['writes'] - writes} poses written in 2 s")
        print(f"paused at frame {held['frame']}: {later['writes'] - writes} poses of it written in 2 s")

        def shows(n):
            """Waits until the bar says frame n and the page's last frame message has the file's frame n, the
            source's and the target's; returns the worst joint's angle from the file's, and the offline
            retarget's, frame n."""
            wait_for(f"the timeline at frame {n}", lambda: (lambda t: t if int(t["frame"]) == n else None)(page.evaluate(TIMELINE)))
            want = world_rotations(bvh, n)
            index = {name: joints.index(name) for name in want}

            def worst():
                pose = page.evaluate(SOURCE_POSE)
                q, t = pose["q"], pose["target"]
                source = max(angle_degrees(want[name], (q[4 * i + 3], q[4 * i], q[4 * i + 1], q[4 * i + 2])) for name, i in index.items())
                target = max(matrix_angle_degrees(m, matrix((t[4 * j + 3], t[4 * j], t[4 * j + 1], t[4 * j + 2])))
                             for j, m in enumerate(target_rotations[n]))
                return max(source, target)
            deadline = time.monotonic() + 10
            w = worst()
            while w > TOLERANCE_DEGREES and time.monotonic() < deadline:
                time.sleep(0.1)
                w = worst()
            return w

        def scrub(n):
            page.evaluate(f"""(() => {{ const s = document.getElementById("timeline-slider"); s.value = {n};
              s.dispatchEvent(new Event("input")); s.dispatchEvent(new Event("change")); return true; }})()""")

        def key(name, code, number):
            for kind in ("keyDown", "keyUp"):
                page.call("Input.dispatchKeyEvent", type=kind, key=name, code=code, windowsVirtualKeyCode=number)

        worst_seen = 0.0
        for n in (100, 1234, frames - 1, 0, 2000):
            scrub(n)
            w = shows(n)
            worst_seen = max(worst_seen, w)
            if w > TOLERANCE_DEGREES:
                fail(f"scrubbed to frame {n}: a joint {w:.4f} degrees from the file's frame {n} or the offline retarget's")
        print(f"scrubbed to 5 frames: every joint within {worst_seen:.5f} degrees of the file's (source) and the offline retarget's (humanik)")

        # A frame on and back, by the arrow keys and by the buttons.
        key("ArrowRight", "ArrowRight", 39)
        if shows(2001) > TOLERANCE_DEGREES:
            fail("the right arrow: frame 2001 not shown")
        key("ArrowLeft", "ArrowLeft", 37)
        if shows(2000) > TOLERANCE_DEGREES:
            fail("the left arrow: frame 2000 not shown")
        page.evaluate('document.getElementById("timeline-forward").click()')
        if shows(2001) > TOLERANCE_DEGREES:
            fail("the step button: frame 2001 not shown")
        page.evaluate('document.getElementById("timeline-back").click()')
        if shows(2000) > TOLERANCE_DEGREES:
            fail("the step back button: frame 2000 not shown")
        if page.evaluate(TIMELINE)["playing"] != "no":
            fail("stepping set the player going")
        print("stepped a frame on and back (keys and buttons)")

        # A loop range, in and out at the frame shown, played at twice the speed: every frame shown within it.
        scrub(500)
        shows(500)
        page.evaluate('document.getElementById("timeline-in").click()')
        scrub(540)
        shows(540)
        page.evaluate('document.getElementById("timeline-out").click()')
        wait_for("the loop range", lambda: (lambda t: t if (t["loopFirst"], t["loopLast"]) == ("500", "540") else None)(page.evaluate(TIMELINE)))
        page.evaluate("""(() => { const s = document.getElementById("timeline-speed"); s.value = "2";
          s.dispatchEvent(new Event("change")); return true; })()""")
        key(" ", "Space", 32)
        wait_for("playing again", lambda: (lambda t: t if t["playing"] == "yes" and t["speed"] == "2" else None)(page.evaluate(TIMELINE)))
        seen = set()
        for _ in range(40):
            seen.add(int(page.evaluate(TIMELINE)["frame"]))
            time.sleep(0.05)
        if min(seen) < 500 or max(seen) > 540 or len(seen) < 5:
            fail(f"looping 500 to 540, the page showed frames {sorted(seen)}")
        print(f"looped 500-540 at 2x: {len(seen)} frames seen, {min(seen)} to {max(seen)}")
        page.evaluate('document.getElementById("timeline-all").click()')
        wait_for("the whole clip looped", lambda: (lambda t: t if (t["loopFirst"], t["loopLast"]) == ("0", str(frames - 1)) else None)(page.evaluate(TIMELINE)))

        # The screenshot, paused on a frame mid-stride.
        page.evaluate('document.getElementById("timeline-play").click()')
        wait_for("paused", lambda: (lambda t: t if t["playing"] == "no" else None)(page.evaluate(TIMELINE)))
        scrub(1500)
        shows(1500)
        time.sleep(0.5)
        shot = page.call("Page.captureScreenshot", format="png")
        with open(os.path.join(out_dir, "timeline_screenshot.png"), "wb") as f:
            f.write(base64.b64decode(shot["data"]))
        fail_on_console_problems(page)
        print("PASS")
        return 0


if __name__ == "__main__":
    sys.exit(main())
