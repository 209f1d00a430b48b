# SPDX-License-Identifier: MIT
"""`animera view FILE` with no live source: a recording of a source (made here by `record --listen`
from `play`), a BVH capture, and a character file without a clip (its rest pose). For each, the
viewer's feed lists the file's stream and every target, the timeline's player has the file's frames
(the recording's 120), and the poses keep coming (the file loops); with `--contacts`, every target's
output has contacts on.

usage: view_files_test.py ANIMERA CAPTURE CHARACTER OUT_DIR
"""
import os
import re
import subprocess
import sys
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import ws_client  # noqa: E402


AVATAR = "/usr/share/doc/castle-game-engine-doc/examples/third_person_navigation/data/avatar/avatar.gltf"


def fail(message):
    print("FAIL: " + message)
    sys.exit(1)


def record_source(animera, capture, path):
    if os.path.exists(path):
        os.remove(path)
    recorder = subprocess.Popen([animera, "record", "--out", path, "--listen", "127.0.0.1:0"], stdout=subprocess.PIPE, text=True)
    line = recorder.stdout.readline()
    m = re.search(r"listening on 127\.0\.0\.1:(\d+)", line)
    if not m:
        recorder.kill()
        fail("record printed " + line)
    subprocess.run([animera, "play", capture, "--to", f"127.0.0.1:{m.group(1)}", "--frames", "120", "--fps", "240", "--quiet"],
                   check=True)
    time.sleep(0.3)
    recorder.send_signal(2)
    out, _ = recorder.communicate(timeout=30)
    print(line + out)


def check_view(animera, path, stream, targets, listed=None, frames=None, contacts=False):
    view = subprocess.Popen([animera, "view", path, "--viewer", "127.0.0.1:0", "--targets", ",".join(targets), "--seconds", "60"] +
                            (["--contacts"] if contacts else []), stdout=subprocess.PIPE, text=True)
    try:
        line = view.stdout.readline()
        m = re.search(r"at http://127\.0\.0\.1:(\d+)/", line)
        if not m:
            fail(f"view {path} printed {line!r}")
        feed = ws_client.Socket("127.0.0.1", int(m.group(1)), timeout=30)
        deadline = time.monotonic() + 60
        scene = feed.next("scene")
        while len(scene["targets"]) < len(targets) and time.monotonic() < deadline:
            scene = feed.next("scene")
        names = [s["name"] for s in scene["streams"]]
        characters = sorted(t["character"] for t in scene["targets"])
        if names != [stream] or len(characters) != len(targets):
            fail(f"{path}: streams {names}, targets {characters}")
        if listed is not None and characters != sorted(listed):
            fail(f"{path}: targets listed as {characters}, not {sorted(listed)}")
        with_contacts = sorted(t["character"] for t in scene["targets"] if t.get("contacts"))
        if with_contacts != (characters if contacts else []):
            fail(f"{path}: targets with contacts on: {with_contacts}, asked {'all' if contacts else 'none'}")
        first = feed.next("frame")
        # The timeline's player, over the file's frames (a recording's: those recorded).
        while frames is not None and first["player"] is None and time.monotonic() < deadline:
            first = feed.next("frame")
        if frames is not None and (first["player"] is None or first["player"]["frames"] != frames):
            fail(f"{path}: the player has {first['player']} for the file's {frames} frames")
        writes = first["streams"][0]["writes"]
        while time.monotonic() < deadline:
            frame = feed.next("frame")
            if frame["streams"][0]["writes"] > writes + 30 and all(t["writes"] > 0 for t in frame["targets"]):
                print(f"{path}: stream {stream}, targets {characters}, source poses {writes} -> {frame['streams'][0]['writes']}")
                return
        fail(f"{path}: the poses did not keep coming")
    finally:
        view.kill()
        view.wait()


def main():
    animera, capture, character, out_dir = sys.argv[1:5]
    os.makedirs(out_dir, exist_ok=True)
    recording = os.path.join(out_dir, "view_source.rec")
    record_source(animera, capture, recording)
    check_view(animera, recording, "01_01", ["humanik", "unity"], frames=120)
    check_view(animera, capture, "capture", ["humanik"], frames=2752)
    check_view(animera, capture, "capture", ["humanik"], contacts=True)  # the viewer's contact markers
    check_view(animera, character, "capture", ["unity"], frames=1)
    # A file target is listed by its stem, as a configuration names it, not by the file's own name
    # (castle-game-engine-doc's avatar calls itself "Armature", its root node's name).
    if os.path.exists(AVATAR):
        check_view(animera, capture, "capture", ["humanik", AVATAR], listed=["humanik", "avatar"])
    else:
        print("avatar check skipped: castle-game-engine-doc is not installed")
    print("PASS")
    return 0


if __name__ == "__main__":
    sys.exit(main())
