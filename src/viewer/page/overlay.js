// SPDX-License-Identifier: MIT
//
// What is drawn over the canvas: a label under each figure shown (its stream, its character, and for a
// target its format and delivery), and an overlay with the page's frame rate, the server stage's
// latency and the drops. Each writes what it shows into data attributes, so a test can read it.
import * as THREE from "/three/build/three.module.js";
import { Duration } from "/panel.js";

export class Labels {
  constructor(element) {
    this.element = element;
    this.shown = [];  // [figure, div]
  }
  // `entries`: [key, figure, title, detail] for each figure shown, left to right.
  Set(entries) {
    this.element.textContent = "";
    this.shown = entries.map(([key, figure, title, detail]) => {
      const div = document.createElement("div");
      div.className = "label";
      div.dataset.key = key;
      const a = document.createElement("div");
      a.className = "character";
      a.textContent = title;
      const b = document.createElement("div");
      b.className = "detail";
      b.textContent = detail;
      div.append(a, b);
      this.element.appendChild(div);
      return [figure, div];
    });
  }
  // Under each figure's lowest joint, on the screen.
  Place(camera, canvas) {
    const v = new THREE.Vector3();
    for (const [figure, div] of this.shown) {
      const drawn = figure.Drawn();
      div.hidden = !drawn;
      if (!drawn) continue;
      v.set(drawn.x, drawn.low, drawn.z).project(camera);
      div.style.left = `${((v.x + 1) / 2) * canvas.clientWidth}px`;
      div.style.top = `${((1 - v.y) / 2) * canvas.clientHeight + 8}px`;
    }
  }
}

export class Overlay {
  constructor(element) {
    this.element = element;
    this.draws = 0;
    this.since = performance.now();
    this.fps = 0;
    this.serverP99 = null;
    this.drops = 0;
  }
  Drew() {
    ++this.draws;
    const now = performance.now();
    if (now - this.since < 1000) return false;
    this.fps = (this.draws * 1000) / (now - this.since);
    this.draws = 0;
    this.since = now;
    this.Show();
    return true;  // once a second
  }
  Stats(s) {
    const server = s.latency.find((l) => l.stage === "server");
    this.serverP99 = server && server.count ? server.p99_ns : null;
    this.drops = s.drops.reduce((n, d) => n + d.count, 0);
    this.Show();
  }
  Show() {
    const d = this.serverP99 === null ? null : Duration(this.serverP99);
    const latency = d === null ? "–" : d.endsWith("s") ? d : `${d} µs`;  // ms and s are marked already
    this.element.textContent = `${this.fps.toFixed(0)} fps · server p99 ${latency} · drops ${this.drops}`;
    this.element.dataset.fps = this.fps.toFixed(1);
    this.element.dataset.serverP99 = this.serverP99 === null ? "" : Duration(this.serverP99);
    this.element.dataset.drops = this.drops;
  }
}
