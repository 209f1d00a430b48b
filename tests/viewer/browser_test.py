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
import contextlib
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


def read_line_matching(process, pattern, lines, stream=None):
    """Reads the process's stdout (or `stream`) until a line matches; keeps every line read in `lines`."""
    while True:
        line = (stream or process.stdout).readline()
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


@contextlib.contextmanager
def processes_and_profile():
    """A list for the processes a test starts and a browser profile directory: the processes killed and
    the directory removed on the way out, however the test ends."""
    processes, profile = [], tempfile.mkdtemp(prefix="animera-chromium-")
    try:
        yield processes, profile
    finally:
        stop(processes)
        shutil.rmtree(profile, ignore_errors=True)


def fail_on_console_problems(page):
    """Fails on any error or warning the page's console showed, but the software GL's ReadPixels stall."""
    page.evaluate("1")  # the events sent before this answer are read
    problems = [p for p in page.console_problems if "GPU stall due to ReadPixels" not in p]
    if problems:
        fail("the console showed: " + " | ".join(problems[:5]))


def open_page(chromium, profile, processes, url, window="1280,1400", prefix=()):
    """Starts a headless Chromium (added to `processes`) with its profile in `profile`, and opens `url`.
    `prefix`: a command Chromium runs under (["taskset", "-c", "0"])."""
    browser = subprocess.Popen([*prefix, chromium, "--headless=new", "--no-sandbox", "--disable-gpu", "--use-angle=swiftshader",
                                "--enable-unsafe-swiftshader", "--no-first-run", f"--window-size={window}",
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
        # Listed by the configuration's names (a file's own name may be its root node's, "Armature").
        if "humanik/" not in targets or "unity/" not in targets or "(vmc)" not in targets or "(native)" not in targets:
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

        # The server's count of recipients is named as the targets name theirs: subscriptions and
        # destinations (the server counts both), never "subscribers" beside them.
        recipients = page.evaluate("""(() => {
          const rows = Array.from(document.querySelectorAll("#stats-totals tr")).map((tr) => [tr.cells[0].textContent, tr.cells[1].textContent]);
          const targets = Array.from(document.querySelectorAll("#target-list li")).map((li) => li.textContent);
          return { rows, targets };
        })()""")
        listed = sum(int(n) for t in recipients["targets"] for n in re.findall(r"(\d+) (?:subscriptions?|destinations?)\b", t))
        total = [v for k, v in recipients["rows"] if k == "subscriptions and destinations"]
        if any("subscriber" in k for k, _ in recipients["rows"]) or total != [str(listed)] or listed != 2:
            fail(f"the server's rows {recipients['rows']} beside the targets {recipients['targets']}")
        print("recipients:", total[0], "=", " + ".join(recipients["targets"]))

        # The latency table fits the panel however long a stage took: a replayed or stalled stage can
        # reach seconds (8,340,271 us) and a count millions.
        overflow = page.evaluate("""(() => {
          const big = { stage: "network_in", count: 12345678, p50_ns: 8340271000, p90_ns: 8340271000, p99_ns: 8340271000, max_ns: 8340271000 };
          window.animeraViewer.Receive({ type: "stats", uptime_ns: 1, datagrams_in: 1, frames_in: 1, frames_out: 1, subscribers: 2, outputs: 2,
            streams_total: 1, frames_in_per_s: 0, frames_out_per_s: 0, latency: [big, Object.assign({}, big, { stage: "server" })], drops: [], streams: [] });
          const panel = document.getElementById("panel").getBoundingClientRect();
          const cells = Array.from(document.querySelectorAll("#stats-latency td"));
          const right = Math.max(...cells.map((td) => td.getBoundingClientRect().right));
          return { panel_right: panel.right, cells_right: right, texts: cells.map((td) => td.textContent),
                   scroll: document.getElementById("panel").scrollWidth, client: document.getElementById("panel").clientWidth };
        })()""")
        if not overflow or overflow["cells_right"] > overflow["panel_right"] or overflow["scroll"] > overflow["client"]:
            fail(f"the latency table overflows the panel: {overflow}")
        print(f"latency table with 8,340,271 us: {' '.join(overflow['texts'][6:12])}, right edge {overflow['cells_right']:.0f} "
              f"within the panel's {overflow['panel_right']:.0f}")

        # With one height, every figure stands 1.7 m tall at one depth, side by side on its own spot,
        # however far the capture walks in its own units (CMU's 0.24 m actor walks some 0.5 m, which
        # scaled to 1.7 m would carry it 3.5 m toward the camera and draw it twice the others' size).
        for _ in range(12):
            drawn = page.evaluate("window.animeraViewer.Figures()")
            slots = [float(x) for x in page.evaluate('document.getElementById("canvas-status").dataset.offsets').split(",")]
            if len(drawn) != 3 or any(abs(d["z"]) > 0.1 or abs(d["x"] - x) > 0.1 or not 1.0 < d["height"] < 2.0 for d, x in zip(drawn, slots)):
                fail(f"with one height, the figures stand at {drawn} (their spots {slots})")
            time.sleep(0.25)
        print("one height:", ", ".join(f"{d['label']} {d['height']:.2f} m at ({d['x']:.2f}, {d['z']:.2f})" for d in drawn))
        # Characters without a mesh are drawn with a volume along each bone (co-located joints have none).
        if any(d["volumes"] < 0.6 * d["bones"] for d in drawn):
            fail(f"bone volumes drawn: {[(d['label'], d['volumes'], d['bones']) for d in drawn]}")
        print("bone volumes:", ", ".join(f"{d['label']} {d['volumes']} of {d['bones']}" for d in drawn))

        def choose(element, value):
            page.evaluate(f"""(() => {{ const e = document.getElementById("{element}");
              if (e.type === "checkbox") e.checked = {str(value).lower()}; else e.value = "{value}";
              e.dispatchEvent(new Event("change")); return true; }})()""")

        # A label under each figure: the source's stream and character, each target's character, stream,
        # format and delivery, left to right as the figures stand, on the canvas.
        shown = page.evaluate("""(() => {
          const r = document.getElementById("canvas").getBoundingClientRect();
          return { canvas: [r.left, r.top, r.right, r.bottom], labels: Array.from(document.querySelectorAll("#labels .label")).map((d) => {
            const b = d.getBoundingClientRect();
            return { key: d.dataset.key, text: d.textContent, x: (b.left + b.right) / 2, top: b.top, hidden: d.hidden };
          }) };
        })()""")
        texts = [label["text"] for label in shown["labels"]]
        xs = [label["x"] for label in shown["labels"]]
        left, top, right, bottom = shown["canvas"]
        if len(texts) != 3 or not texts[0].startswith("mocap") or "source" not in texts[0] \
                or not all("mocap → " in t and "latest" in t for t in texts[1:]) or not ("unity" in texts[1] and "humanik" in texts[2]) \
                or xs != sorted(xs) or not all(left <= label["x"] <= right and top <= label["top"] <= bottom for label in shown["labels"]):
            fail(f"labels under the figures: {shown}")
        print("labels:", " | ".join(texts))

        # The overlay: the page's frame rate, the server stage's p99 as the latency table shows it, the drops.
        def overlay_state():
            return page.evaluate("""(() => {
              const o = document.getElementById("overlay");
              const row = document.querySelector('#stats-latency tr[data-stage="server"]');
              return { text: o.textContent, fps: Number(o.dataset.fps || 0), p99: o.dataset.serverP99, drops: Number(o.dataset.drops),
                       table_p99: row ? row.cells[4].textContent : null,
                       table_drops: Array.from(document.querySelectorAll("#stats-drops li[data-count]")).reduce((n, li) => n + Number(li.dataset.count), 0) };
            })()""")
        o = wait_for("the overlay to show the frame rate and the server's latency", lambda: (
            lambda o: o if o["fps"] > 0 and o["p99"] and o["p99"] == o["table_p99"] and o["drops"] == o["table_drops"] else None)(overlay_state()),
            timeout=15)
        print("overlay:", o["text"])

        # The last 10 s as graphs: frame message intervals, each stage's p99 (the newest equal to the
        # latency table's), drops per second, each with several points.
        def graphs():
            g = page.evaluate("""(() => {
              const of = (id) => { const d = document.getElementById(id).dataset; return { points: Number(d.points || 0), last: JSON.parse(d.last || "{}") }; };
              const row = document.querySelector('#stats-latency tr[data-stage="server"]');
              return { intervals: of("graph-intervals"), latency: of("graph-latency"), drops: of("graph-drops"),
                       table_p99: row ? parseFloat(row.cells[4].textContent) : null };
            })()""")
            server = g["latency"]["last"].get("server")
            ok = g["intervals"]["points"] >= 3 and g["latency"]["points"] >= 3 and g["drops"]["points"] >= 2 and server is not None \
                and g["table_p99"] is not None and abs(server - g["table_p99"]) <= 0.05 * g["table_p99"] + 0.1
            return g if ok else None
        g = wait_for("the graphs of the last 10 s", graphs, timeout=30)
        print(f"graphs: {g['intervals']['points']} frame intervals, {g['latency']['points']} latency points (server p99 "
              f"{g['latency']['last']['server']:.1f} us, the table's {g['table_p99']}), {g['drops']['points']} drop rates")

        # Camera presets look from the front, the side and above.
        def look(preset):
            choose("camera-select", preset)
            return page.evaluate("window.animeraViewer.Camera()")["direction"]
        views = {preset: look(preset) for preset in ("side", "top", "front")}
        if views["side"][0] < 0.95 or views["top"][1] < 0.99 or views["front"][2] < 0.95:
            fail(f"camera presets look from {views}")
        print("camera presets:", {k: [round(x, 2) for x in v] for k, v in views.items()})

        # In an 800 px tall window every section of the panel is reachable: each folds to its heading,
        # and folded, all headings fit.
        page.call("Emulation.setDeviceMetricsOverride", width=1280, height=800, deviceScaleFactor=1, mobile=False)
        folded = page.evaluate("""(() => {
          const sections = Array.from(document.querySelectorAll("#panel details.section"));
          sections.forEach((d) => { d.open = false; });
          const out = sections.map((d) => [d.querySelector("summary").textContent, d.getBoundingClientRect().bottom]);
          sections.forEach((d) => { d.open = true; });
          return out;
        })()""")
        page.call("Emulation.clearDeviceMetricsOverride")
        if len(folded) < 5 or any(bottom > 800 for _, bottom in folded):
            fail(f"folded, the panel's sections end at {folded}")
        print("sections folded:", ", ".join(f"{name} {bottom:.0f} px" for name, bottom in folded))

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

        # Mapping at a glance: the map's unmapped joints marked on the first target, and a click on one
        # of its mapped joints names the source joint it is mapped from.
        coverage_of_first = page.evaluate("""(() => ({
          mapped: Array.from(document.querySelectorAll("#coverage-mapped li")).map((li) => [li.dataset.joint, li.dataset.source]),
          unmapped: document.querySelectorAll("#coverage-unmapped li").length,
          character: document.getElementById("coverage-summary").textContent.split(":")[0] }))()""")
        marked = [d["unmapped"] for d in page.evaluate("window.animeraViewer.Figures()") if d["label"] == coverage_of_first["character"]]
        if marked != [coverage_of_first["unmapped"]] or not coverage_of_first["unmapped"]:
            fail(f"unmapped joints marked {marked}, the coverage lists {coverage_of_first['unmapped']}")
        sources = dict(coverage_of_first["mapped"])
        clicked = {}

        def click():
            point = page.evaluate(f"window.animeraViewer.JointOnScreen({json.dumps(list(sources))})")
            if not point:
                fail("no mapped joint on screen")
            page.call("Input.dispatchMouseEvent", type="mousePressed", x=point["x"], y=point["y"], button="left", buttons=1, clickCount=1)
            page.call("Input.dispatchMouseEvent", type="mouseReleased", x=point["x"], y=point["y"], button="left", buttons=0, clickCount=1)
            time.sleep(0.1)
            info = page.evaluate('Object.assign({text: document.getElementById("joint-info").textContent}, document.getElementById("joint-info").dataset)')
            clicked.update(point=point, info=info)
            return info.get("joint") == point["joint"]
        wait_for("a click on a mapped joint to name its source", click, timeout=20)
        if clicked["info"]["sources"] != sources[clicked["point"]["joint"]] or clicked["info"]["unmapped"] != "no":
            fail(f"clicking {clicked['point']} shows {clicked['info']}, the map says {sources[clicked['point']['joint']]}")
        print(f"mapping: {marked[0]} unmapped joints marked; click:", clicked["info"]["text"])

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
        humanik = page.evaluate('document.querySelector("#target-list li[data-character=humanik]").dataset.id')
        choose("target-select", humanik)
        shown = canvas_status()["offsets"].split(",")
        coverage = page.evaluate('document.getElementById("coverage-summary").textContent')
        if len(shown) != 2 or not coverage.startswith("humanik:"):
            fail(f"with humanik picked: figures at {shown}, coverage '{coverage}'")
        print("picked humanik:", coverage)

        # Nothing the page did showed an error or a warning in the console (a missing file included),
        # but for the GL driver's note that the canvas's pixels were read back: with --disable-gpu the
        # browser's software compositor reads every WebGL frame back to draw it (the page reads none).
        fail_on_console_problems(page)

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
