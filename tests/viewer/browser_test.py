# SPDX-License-Identifier: MIT
"""The viewer in a real browser: headless Chromium, driven over the DevTools protocol, loads the page
from a running `animera serve --viewer` fed by `animera play`, with a subscriber (`animera record
--subscribe`) and a VMC destination, and the test asserts what the page shows: the stream and both
targets listed, the frame counter advancing, stats equal to the feed's and within the server's, the
canvas drawn, the fidelity list, a joint's name on hover, and no error or warning in the console. It
saves a screenshot.

usage: browser_test.py ANIMERA CAPTURE OUT_DIR; exit 77 (skipped) only when Chromium is not installed.
"""
import base64
import json
import math
import os
import re
import shutil
import socket
import struct
import subprocess
import sys
import tempfile
import threading
import time
import urllib.request
import zlib

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import ws_client  # noqa: E402

# Generous: Chromium's software WebGL on a loaded 2-core machine takes seconds to start.
TIMEOUT = 90.0


def fail(message):
    print("FAIL: " + message)
    sys.exit(1)


def wait_for(what, predicate, timeout=TIMEOUT):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        value = predicate()
        if value:
            return value
        time.sleep(0.25)
    fail("timed out waiting for " + what)


def read_line_matching(process, pattern, lines):
    """Reads the process's stdout until a line matches; keeps every line read in `lines`."""
    while True:
        line = process.stdout.readline()
        if not line:
            fail(f"the process ended before printing /{pattern}/: {''.join(lines)}")
        lines.append(line)
        m = re.search(pattern, line)
        if m:
            return m


class DevTools:
    """One page of a Chromium, over its DevTools WebSocket."""

    def __init__(self, port):
        targets = json.load(urllib.request.urlopen(f"http://127.0.0.1:{port}/json/list", timeout=10))
        page = next(t for t in targets if t["type"] == "page")
        url = page["webSocketDebuggerUrl"]
        path = url.split(str(port), 1)[1]
        self.ws = ws_client.Socket("127.0.0.1", port, path=path, protocol=None, timeout=TIMEOUT)
        self.next_id = 0
        self.console_problems = []  # the page's errors and warnings, as the console would show them

    def note(self, event):
        method, params = event.get("method"), event.get("params", {})
        if method == "Runtime.consoleAPICalled" and params.get("type") in ("error", "warning", "assert"):
            text = " ".join(str(a.get("value", a.get("description", ""))) for a in params.get("args", []))
            self.console_problems.append(f"console.{params['type']}: {text}")
        elif method == "Runtime.exceptionThrown":
            self.console_problems.append("exception: " + params.get("exceptionDetails", {}).get("text", ""))
        elif method == "Log.entryAdded" and params.get("entry", {}).get("level") in ("error", "warning"):
            entry = params["entry"]
            self.console_problems.append(f"{entry['level']}: {entry.get('text', '')} {entry.get('url', '')}")

    def call(self, method, **params):
        self.next_id += 1
        self.ws.send({"id": self.next_id, "method": method, "params": params})
        while True:
            m = self.ws.message()
            if "method" in m:
                self.note(m)
            if m.get("id") == self.next_id:
                if "error" in m:
                    fail(f"{method}: {m['error']}")
                return m.get("result", {})

    def evaluate(self, expression):
        r = self.call("Runtime.evaluate", expression=expression, returnByValue=True)
        if "exceptionDetails" in r:
            return None
        return r["result"].get("value")


def find_chromium():
    """Chromium's path; exits 77 (skipped) when it is not installed."""
    chromium = shutil.which("chromium") or shutil.which("chromium-browser")
    if not chromium:
        print("SKIP: chromium is not installed (tools/setup.sh installs it)")
        sys.exit(77)
    return chromium


def stop(processes):
    for p in processes:
        if p.poll() is None:
            p.kill()
            p.wait()


def open_page(chromium, profile, processes, url):
    """Starts a headless Chromium (added to `processes`) with its profile in `profile`, and opens `url`."""
    browser = subprocess.Popen([chromium, "--headless=new", "--no-sandbox", "--disable-gpu", "--use-angle=swiftshader",
                                "--enable-unsafe-swiftshader", "--no-first-run", "--window-size=1280,1400",
                                f"--user-data-dir={profile}", "--remote-debugging-port=0", "about:blank"],
                               stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    processes.append(browser)
    devtools_port = None
    while devtools_port is None:
        line = browser.stderr.readline()
        if not line:
            fail("chromium ended before opening its DevTools port")
        m = re.search(r"DevTools listening on ws://127\.0\.0\.1:(\d+)/", line)
        if m:
            devtools_port = int(m.group(1))
    # Chromium goes on logging (software GL's warnings): read it all, or a full pipe would stall it.
    threading.Thread(target=lambda: [None for _ in browser.stderr], daemon=True).start()
    page = DevTools(devtools_port)
    page.call("Page.enable")
    page.call("Runtime.enable")
    page.call("Log.enable")
    page.call("Page.navigate", url=url)
    return page


# What the page shows, read from its DOM.
PAGE_STATE = """(() => {
  const q = (s) => Array.from(document.querySelectorAll(s));
  const counter = document.getElementById("frame-counter").dataset;
  const stats = document.getElementById("stats").dataset;
  return {
    connected: document.body.dataset.connected,
    streams: q("#stream-list li").map((li) => li.dataset.name),
    targets: q("#target-list li").map((li) => li.dataset.character + "/" + li.textContent),
    frames: Number(counter.count), writes: Number(counter.writes),
    uptime_ns: stats.uptimeNs, frames_in: Number(stats.framesIn || 0), subscribers: Number(stats.subscribers || 0),
    outputs: Number(stats.outputs || 0),
    latency_stages: q("#stats-latency tr[data-stage]").map((tr) => tr.dataset.stage),
    fidelity: q("#fidelity-list li").map((li) => [li.dataset.joint, Number(li.dataset.degrees)]),
    coverage: document.getElementById("coverage-summary").textContent,
    mapped: q("#coverage-mapped li").length,
    tip: document.getElementById("tip").hidden ? "" : document.getElementById("tip").textContent,
  };
})()"""


def png_pixels_differing(png, background=(0x1D, 0x20, 0x26)):
    """Counts pixels of an 8-bit RGB or RGBA PNG that differ from the background."""
    assert png[:8] == b"\x89PNG\r\n\x1a\n", "not a PNG"
    pos, idat, width, height, channels = 8, b"", 0, 0, 0
    while pos < len(png):
        length, kind = struct.unpack(">I4s", png[pos:pos + 8])
        data = png[pos + 8:pos + 8 + length]
        if kind == b"IHDR":
            width, height, depth, colour = struct.unpack(">IIBB", data[:10])
            assert depth == 8 and colour in (2, 6), f"PNG depth {depth} colour type {colour}"
            channels = 3 if colour == 2 else 4
        elif kind == b"IDAT":
            idat += data
        pos += 12 + length
    raw = zlib.decompress(idat)
    stride = width * channels
    previous = bytearray(stride)
    differing = 0
    for y in range(height):
        f = raw[y * (stride + 1)]
        line = bytearray(raw[y * (stride + 1) + 1:(y + 1) * (stride + 1)])
        for i in range(stride):
            a = line[i - channels] if i >= channels else 0
            b = previous[i]
            c = previous[i - channels] if i >= channels else 0
            if f == 1:
                line[i] = (line[i] + a) & 0xFF
            elif f == 2:
                line[i] = (line[i] + b) & 0xFF
            elif f == 3:
                line[i] = (line[i] + (a + b) // 2) & 0xFF
            elif f == 4:
                p = a + b - c
                pa, pb, pc = abs(p - a), abs(p - b), abs(p - c)
                line[i] = (line[i] + (a if pa <= pb and pa <= pc else b if pb <= pc else c)) & 0xFF
        for x in range(0, stride, channels):
            if sum(abs(line[x + k] - background[k]) for k in range(3)) > 30:
                differing += 1
        previous = line
    return differing, width, height


def main():
    animera, capture, out_dir = sys.argv[1:4]
    chromium = find_chromium()
    os.makedirs(out_dir, exist_ok=True)
    processes = []
    profile = None
    try:
        vmc_sink = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        vmc_sink.bind(("127.0.0.1", 0))
        serve = subprocess.Popen([animera, "serve", "--viewer", "127.0.0.1:0", "--ingress", "127.0.0.1:0", "--subscribers",
                                  "127.0.0.1:0", "--vmc-out", f"127.0.0.1:{vmc_sink.getsockname()[1]}", "--no-display"],
                                 stdout=subprocess.PIPE, text=True)
        processes.append(serve)
        serve_lines = []
        ingress = read_line_matching(serve, r"ingress (127\.0\.0\.1:\d+)", serve_lines).group(1)
        subscribers = read_line_matching(serve, r"subscribers (127\.0\.0\.1:\d+)", serve_lines).group(1)
        viewer_port = int(read_line_matching(serve, r"viewer http://127\.0\.0\.1:(\d+)/", serve_lines).group(1))
        processes.append(subprocess.Popen([animera, "play", capture, "--to", ingress, "--stream", "mocap", "--loop", "--quiet"]))
        recording = os.path.join(out_dir, "browser_test_subscriber.rec")
        processes.append(subprocess.Popen([animera, "record", "--out", recording, "--subscribe", subscribers, "--stream", "mocap",
                                           "--character", "humanik"], stdout=subprocess.DEVNULL))

        profile = tempfile.mkdtemp(prefix="animera-chromium-")
        page = open_page(chromium, profile, processes, f"http://127.0.0.1:{viewer_port}/")

        state = wait_for("the page to show the stream, both targets, stats and fidelity", lambda: (
            lambda s: s if s and s["connected"] == "yes" and s["streams"] == ["mocap"] and len(s["targets"]) == 2
            and s["frames"] > 10 and s["frames_in"] > 0 and s["subscribers"] == 2 and s["fidelity"]
            else None)(page.evaluate(PAGE_STATE)))
        print("page:", json.dumps({k: state[k] for k in ("streams", "targets", "frames", "frames_in", "subscribers")}))
        targets = " | ".join(state["targets"])
        if "HumanIK" not in targets or "Unity" not in targets or "(vmc)" not in targets or "(native)" not in targets:
            fail("targets listed: " + targets)
        if "server" not in state["latency_stages"]:
            fail(f"latency stages shown: {state['latency_stages']}")
        if "mapped" not in state["coverage"] or state["mapped"] < 10:
            fail(f"coverage shown: {state['coverage']}, {state['mapped']} mapped pairs listed")
        if len(state["fidelity"]) < 8:
            fail(f"fidelity list: {state['fidelity']}")
        degrees = [d for _, d in state["fidelity"]]
        if degrees != sorted(degrees, reverse=True):
            fail(f"fidelity list not worst first: {degrees}")

        # The frame counter and the source's poses advance.
        time.sleep(1.5)
        later = page.evaluate(PAGE_STATE)
        if not (later["frames"] > state["frames"] and later["writes"] > state["writes"]):
            fail(f"frames did not advance: {state['frames']}/{state['writes']} then {later['frames']}/{later['writes']}")

        # The stats the page shows are the feed's: read the feed here until a stats message with the
        # uptime the page shows comes by, and compare.
        # Both sides are kept by uptime: on a loaded machine the page and the feed are rarely read
        # within the same stats interval, but a snapshot both showed is found.
        feed = ws_client.Socket("127.0.0.1", viewer_port)
        page_seen, feed_seen = {}, {}

        def same_snapshot():
            message = feed.next("stats")
            feed_seen[str(message["uptime_ns"])] = message
            page_state = page.evaluate(PAGE_STATE)
            page_seen[page_state["uptime_ns"]] = page_state
            both = [u for u in page_seen if u in feed_seen]
            return (page_seen[both[0]], feed_seen[both[0]]) if both else None
        page_state, message = wait_for("the page and the feed to show the same stats snapshot", same_snapshot, timeout=60)
        if page_state["frames_in"] != message["frames_in"] or page_state["subscribers"] != message["subscribers"] \
                or page_state["outputs"] != message["outputs"]:
            fail(f"page stats {page_state} differ from the feed's {message}")

        # A joint's name on hover: move the mouse onto the first visible joint. The figures move, so a
        # joint may have left the point by the time the page handles the move: each try aims at where
        # the joint is then, and the tip must name the joint aimed at.
        hovered = {}

        def hover():
            point = page.evaluate("window.animeraViewer.JointOnScreen()")
            if not point:
                fail("no joint on screen")
            page.call("Input.dispatchMouseEvent", type="mouseMoved", x=point["x"], y=point["y"])
            time.sleep(0.1)
            tip = page.evaluate(PAGE_STATE)["tip"]
            hovered.update(point=point, tip=tip)
            return tip
        tip = wait_for("a joint name on hover", hover, timeout=15)
        if hovered["point"]["joint"] not in tip:
            fail(f"hovering {hovered['point']} shows '{tip}'")
        print("hover:", tip)

        shot = page.call("Page.captureScreenshot", format="png")
        path = os.path.join(out_dir, "viewer_screenshot.png")
        with open(path, "wb") as f:
            f.write(base64.b64decode(shot["data"]))
        # Counted on a half-size copy: pure-Python PNG decoding is slow.
        small = page.call("Page.captureScreenshot", format="png", clip={"x": 0, "y": 0, "width": 1280, "height": 1200, "scale": 0.5})
        differing, width, height = png_pixels_differing(base64.b64decode(small["data"]))
        print(f"screenshot {path}: {width}x{height}, {differing} pixels differ from the background")
        if differing < 0.02 * width * height:
            fail("the screenshot is nearly blank")

        # Overlaid, every figure stands at the origin; side by side, each has its own place. Joint axes
        # show on every figure shown.
        def choose(element, value):
            page.evaluate(f"""(() => {{ const e = document.getElementById("{element}");
              if (e.type === "checkbox") e.checked = {str(value).lower()}; else e.value = "{value}";
              e.dispatchEvent(new Event("change")); return true; }})()""")

        def canvas_status():
            return page.evaluate('Object.assign({}, document.getElementById("canvas-status").dataset)')
        side = canvas_status()["offsets"].split(",")
        if len(side) != 3 or len(set(side)) != 3:
            fail(f"side by side, the figures stand at {side}")
        choose("layout-select", "overlay")
        overlaid = canvas_status()["offsets"].split(",")
        if [float(x) for x in overlaid] != [0.0, 0.0, 0.0]:
            fail(f"overlaid, the figures stand at {overlaid}")
        choose("axes-toggle", True)
        wait_for("joint axes on all three figures", lambda: canvas_status().get("axisFigures") == "3", timeout=15)
        choose("layout-select", "side")
        print("layout and axes: side by side at", side, "overlaid at", overlaid, "axes on 3 figures")

        # The mouse orbits (left drag) and zooms (wheel).
        view = page.evaluate("window.animeraViewer.Camera()")
        x, y = hovered["point"]["x"], hovered["point"]["y"]
        page.call("Input.dispatchMouseEvent", type="mousePressed", x=x, y=y, button="left", buttons=1, clickCount=1)
        for step in range(1, 11):
            page.call("Input.dispatchMouseEvent", type="mouseMoved", x=x + 20 * step, y=y, button="left", buttons=1)
        page.call("Input.dispatchMouseEvent", type="mouseReleased", x=x + 200, y=y, button="left", buttons=0, clickCount=1)
        turned = page.evaluate("window.animeraViewer.Camera()")
        cosine = sum(a * b for a, b in zip(view["direction"], turned["direction"]))
        if cosine > 0.99:
            fail(f"dragging did not orbit: {view} then {turned}")
        for _ in range(3):  # each wheel step dollies by 1/0.95 (OrbitControls)
            page.call("Input.dispatchMouseEvent", type="mouseWheel", x=x, y=y, deltaX=0, deltaY=300)
        zoomed = wait_for("the wheel to zoom", lambda: (lambda c: c if c["distance"] > turned["distance"] * 1.1 else None)(
            page.evaluate("window.animeraViewer.Camera()")), timeout=15)
        print(f"orbit: turned {math.degrees(math.acos(max(-1.0, min(1.0, cosine)))):.0f} degrees; "
              f"zoom: {turned['distance']:.2f} m -> {zoomed['distance']:.2f} m")

        # Picking one target shows the source and that target, and its coverage.
        humanik = page.evaluate('document.querySelector("#target-list li[data-character=HumanIK]").dataset.id')
        choose("target-select", humanik)
        shown = canvas_status()["offsets"].split(",")
        coverage = page.evaluate('document.getElementById("coverage-summary").textContent')
        if len(shown) != 2 or not coverage.startswith("HumanIK:"):
            fail(f"with HumanIK picked: figures at {shown}, coverage '{coverage}'")
        print("picked HumanIK:", coverage)

        # Nothing the page did showed an error or a warning in the console (a missing file included),
        # but for the GL driver's note that the canvas's pixels were read back: with --disable-gpu the
        # browser's software compositor reads every WebGL frame back to draw it (the page reads none).
        page.evaluate("1")
        problems = [p for p in page.console_problems if "GPU stall due to ReadPixels" not in p]
        if problems:
            fail("the console showed: " + " | ".join(problems[:5]))

        # Stop the server: what the page showed never exceeds what its summary counts.
        serve.send_signal(2)
        summary, _ = serve.communicate(timeout=30)
        m = re.search(r"(\d+) frames in", summary)
        if not m or int(m.group(1)) < later["frames_in"]:
            fail(f"server summary {summary!r} against the page's frames in {later['frames_in']}")
        print("server:", summary.splitlines()[0])
        print("PASS")
        return 0
    finally:
        stop(processes)
        if profile:
            shutil.rmtree(profile, ignore_errors=True)


if __name__ == "__main__":
    sys.exit(main())
