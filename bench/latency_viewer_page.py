#!/usr/bin/env python3
# SPDX-License-Identifier: MIT
"""`animera bench latency --viewer` with a real page: headless Chromium showing four skinned characters.

Each run starts `animera bench latency --viewer --viewer-characters A,B,C,D --viewer-hold` (four
humanoids of castle-game-engine-doc: the avatar, a soldier, a knight and a humanoid, each copied with
its buffers and images inside it, as when the results were measured; both servers have
the four as destinations, only the second a viewer), opens the viewer's page in headless Chromium (software WebGL, on the same cores), waits until
all four characters are drawn as meshes, then lets the bench measure; the page keeps rendering
throughout. It prints each run's report, then the medians of the runs' ratios, with viewer over
without: round trip and server stage, p50 and p99.

usage: latency_viewer_page.py ANIMERA [--runs N] [--seconds S] [--out FILE] [--bench-cpus LIST] [--browser-cpus LIST]
(--bench-cpus, --browser-cpus: the CPUs the bench, with its servers, and Chromium may run on, as taskset
takes them; by default both share every CPU.)
"""
import argparse
import base64
import json
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import threading
import time
import urllib.parse

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "tests", "viewer"))
from browser_test import fail, open_page, read_line_matching, stop, wait_for  # noqa: E402
from mesh_checks import AVATAR  # noqa: E402

EXAMPLES = "/usr/share/doc/castle-game-engine-doc/examples/"
CHARACTERS = [AVATAR, EXAMPLES + "advanced_editor/advanced_loading_designs/data/soldier/soldier1.gltf",
              EXAMPLES + "animations/deprecated_resource_animations/data/knight_single_gltf/knight.gltf",
              EXAMPLES + "animations/expose_transformations_to_animate_children/data/humanoid/humanoid.gltf"]

# Figures drawn as meshes (no bone volumes) and the page's frames per second.
MESHES = """(() => {
  const drawn = window.animeraViewer.Figures().filter((d) => d.volumes === 0 && d.bones > 0);
  return { meshes: drawn.length, fps: Number(document.getElementById("overlay").dataset.fps || 0) };
})()"""


def self_contained(path, directory):
    """A copy of the glTF at `path` in `directory` with the files its buffers and images name put inside
    it as data URIs; its path."""
    with open(path) as f:
        gltf = json.load(f)
    for item in gltf.get("buffers", []) + gltf.get("images", []):
        uri = item.get("uri", "")
        if uri and not uri.startswith("data:"):
            kind = {".png": "image/png", ".jpg": "image/jpeg", ".jpeg": "image/jpeg"}.get(os.path.splitext(uri)[1].lower(),
                                                                                      "application/octet-stream")
            with open(os.path.join(os.path.dirname(path), urllib.parse.unquote(uri)), "rb") as f:
                item["uri"] = f"data:{kind};base64," + base64.b64encode(f.read()).decode()
    copy = os.path.join(directory, os.path.basename(path))
    with open(copy, "w") as f:
        json.dump(gltf, f)
    return copy


def pinned(cpus):
    return ["taskset", "-c", cpus] if cpus else []


def run_once(animera, chromium, seconds, characters, bench_cpus=None, browser_cpus=None):
    processes, profile = [], tempfile.mkdtemp(prefix="animera-chromium-")
    try:
        bench = subprocess.Popen([*pinned(bench_cpus), animera, "bench", "latency", "--viewer", "--viewer-characters", ",".join(characters),
                                  "--viewer-hold", "--seconds", str(seconds)],
                                 stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        processes.append(bench)
        url = read_line_matching(bench, r"bench latency: viewer (http://\S+)", [], bench.stderr).group(1)
        # The rest of its stderr, but the avatar's note (its nodes' pose is not its bind pose), once per load.
        threading.Thread(target=lambda: [sys.stderr.write(x) for x in bench.stderr if "is not the bind pose" not in x], daemon=True).start()
        page = open_page(chromium, profile, processes, url, window="1280,900", prefix=pinned(browser_cpus))
        # All of the stream's targets, side by side: the four characters and the bench's subscription (humanik).
        wait_for("the page's targets", lambda: page.evaluate('document.querySelectorAll("#target-list li").length') == len(characters) + 1)
        page.evaluate("""(() => { const e = document.getElementById("target-select"); e.value = "*";
          e.dispatchEvent(new Event("change")); return true; })()""")
        shown = wait_for(f"{len(characters)} meshes drawn", lambda: (lambda s: s if s and s["meshes"] == len(characters) else None)(
            page.evaluate(MESHES)))
        bench.stdin.write("measure\n")
        bench.stdin.flush()
        time.sleep(seconds / 2)
        during = page.evaluate(MESHES)
        out, _ = bench.communicate(timeout=seconds + 120)
        if bench.returncode != 0:
            fail(f"the bench failed: {out}")
        if during["meshes"] != len(characters):
            fail(f"the page drew {during['meshes']} meshes while the bench measured")
        result = json.loads(out.strip().splitlines()[-1])
        note = f"  page: {len(characters)} meshes drawn, {shown['fps']:.0f} fps before measuring, {during['fps']:.0f} fps during\n"
        return out + note, result
    finally:
        stop(processes)
        shutil.rmtree(profile, ignore_errors=True)


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("animera")
    parser.add_argument("--runs", type=int, default=5)
    parser.add_argument("--seconds", type=float, default=10)
    parser.add_argument("--out", help="where the raw reports go (and stdout)")
    parser.add_argument("--bench-cpus", help="the CPUs the bench and its servers run on (taskset -c)")
    parser.add_argument("--browser-cpus", help="the CPUs Chromium runs on (taskset -c)")
    args = parser.parse_args()
    chromium = shutil.which("chromium") or shutil.which("chromium-browser")
    if not chromium or not all(os.path.exists(c) for c in CHARACTERS):
        print("chromium or castle-game-engine-doc is not installed (tools/setup.sh installs them)")
        return 77
    text, ratios = "", []
    directory = tempfile.mkdtemp(prefix="animera-characters-")
    try:
        characters = [self_contained(c, directory) for c in CHARACTERS]
        for run in range(args.runs):
            report, result = run_once(args.animera, chromium, args.seconds, characters, args.bench_cpus, args.browser_cpus)
            text += f"== run {run + 1} of {args.runs}: animera bench latency --viewer --viewer-characters "
            text += ",".join(os.path.basename(c) for c in CHARACTERS)
            text += f" --viewer-hold --seconds {args.seconds:g}, headless Chromium on the page"
            text += f" (bench on CPUs {args.bench_cpus or 'all'}, Chromium on {args.browser_cpus or 'all'})\n" + report
            ratios.append(result["viewer_ratio"])
            print(report, end="", flush=True)
    finally:
        shutil.rmtree(directory, ignore_errors=True)
    summary = "medians of the runs, viewer / none:"
    for key in ("p50", "p99", "stage_p50", "stage_p99"):
        values = [r[key] for r in ratios]
        summary += f" {key} {statistics.median(values):.3f} ({', '.join(f'{v:.3f}' for v in values)});"
    text += summary + "\n"
    print(summary)
    if args.out:
        with open(args.out, "w") as f:
            f.write(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
