// SPDX-License-Identifier: MIT
//
// The last 10 s at a glance: the interval between frame messages as the page receives them, the
// server's per-stage p99 latency and the drops per second, each a small line graph with its newest
// value and its peak written beside it (and in data attributes, for tests).
const kSeconds = 10;
const kColours = ["#6fa8ff", "#f0b040", "#60d090", "#e06060"];

class Graph {
  constructor(canvas, unit) {
    this.canvas = canvas;
    this.unit = unit;
    this.series = new Map();  // name -> [[time ms, value]]
  }
  Add(name, now, value) {
    if (!this.series.has(name)) this.series.set(name, []);
    const points = this.series.get(name);
    points.push([now, value]);
    while (points.length && points[0][0] < now - kSeconds * 1000) points.shift();
  }
  Draw(now) {
    const c = this.canvas, g = c.getContext("2d");
    const w = c.width, h = c.height;
    g.clearRect(0, 0, w, h);
    let peak = 0;
    for (const points of this.series.values()) for (const [, v] of points) peak = Math.max(peak, v);
    const top = peak > 0 ? peak * 1.1 : 1;
    g.strokeStyle = "#3b414b";
    g.strokeRect(0.5, 0.5, w - 1, h - 1);
    const legend = [];
    [...this.series].forEach(([name, points], i) => {
      g.strokeStyle = kColours[i % kColours.length];
      g.beginPath();
      points.forEach(([t, v], k) => {
        const x = w - ((now - t) / (kSeconds * 1000)) * w, y = h - 2 - (v / top) * (h - 4);
        if (k === 0) g.moveTo(x, y); else g.lineTo(x, y);
      });
      g.stroke();
      const last = points.length ? points[points.length - 1][1] : 0;
      legend.push(`${name} ${Format(last)}`);
    });
    const counts = [...this.series.values()].map((p) => p.length);
    this.canvas.dataset.points = counts.length ? Math.min(...counts) : 0;
    this.canvas.dataset.peak = peak;
    this.canvas.dataset.last = JSON.stringify(Object.fromEntries([...this.series.keys()].map((name) => [name, this.Last(name)])));
    const caption = this.canvas.nextElementSibling;
    if (caption) caption.textContent = `${legend.join(" · ")} ${this.unit}; peak ${Format(peak)}`;
  }
  Last(name) {
    const points = this.series.get(name);
    return points && points.length ? points[points.length - 1][1] : null;
  }
}

function Format(v) { return v >= 100 ? v.toFixed(0) : v.toFixed(1); }

export class Graphs {
  constructor(intervals, latency, drops) {
    this.intervals = new Graph(intervals, "ms");
    this.latency = new Graph(latency, "µs p99");
    this.drops = new Graph(drops, "/s");
    this.lastFrameAt = null;
    this.lastDrops = null;
    this.lastUptime = null;
  }
  Frame(now) {
    if (this.lastFrameAt !== null) this.intervals.Add("frames", now, now - this.lastFrameAt);
    this.lastFrameAt = now;
  }
  Stats(s, now) {
    for (const l of s.latency) if (l.count) this.latency.Add(l.stage, now, l.p99_ns / 1000);
    const drops = s.drops.reduce((n, d) => n + d.count, 0);
    if (this.lastDrops !== null && s.uptime_ns > this.lastUptime) {
      this.drops.Add("drops", now, Math.max(drops - this.lastDrops, 0) / ((s.uptime_ns - this.lastUptime) / 1e9));
    }
    this.lastDrops = drops;
    this.lastUptime = s.uptime_ns;
  }
  Draw(now) {
    this.intervals.Draw(now);
    this.latency.Draw(now);
    this.drops.Draw(now);
  }
}
