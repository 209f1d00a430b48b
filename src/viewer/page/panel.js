// SPDX-License-Identifier: MIT
//
// The side panel: what the server said, as lists and tables. Each function fills its part of the DOM
// from one message; what it shows it also writes into data attributes, so a test can read it.
import * as THREE from "/three/build/three.module.js";
import { FidelityColour } from "/figure.js";

export const $ = (id) => document.getElementById(id);

export function Text(element, text) { element.textContent = text; return element; }
export function Item(list, text, data) {
  const li = Text(document.createElement("li"), text);
  for (const [k, v] of Object.entries(data || {})) li.dataset[k] = v;
  list.appendChild(li);
  return li;
}
export function Fill(select, options, keep) {
  const previous = keep ? select.value : "";
  select.textContent = "";
  for (const [value, label] of options) {
    const o = Text(document.createElement("option"), label);
    o.value = value;
    select.appendChild(o);
  }
  if (options.some(([v]) => v === previous)) select.value = previous;
}

export function Count(n, one, many) { return `${n} ${n === 1 ? one : many}`; }

// The recipients of an output: a subscription is a client that asked; a destination, one the
// configuration names. The server's total counts both, and the panel says so in the same words.
export function Recipients(t) { return `${Count(t.subscriptions, "subscription", "subscriptions")}, ${Count(t.destinations, "destination", "destinations")}`; }

export function ShowLists(scene) {
  const streams = $("stream-list"), targets = $("target-list");
  streams.textContent = "";
  targets.textContent = "";
  for (const s of scene.streams) Item(streams, `${s.name}: ${s.character || "(unnamed)"}, ${s.joints.length} joints, ${s.axes}`, { name: s.name });
  for (const t of scene.targets) {
    Item(targets, `${t.stream} → ${t.character} (${t.format}): ${t.joints.length} joints, ${Recipients(t)}`,
         { id: t.id, stream: t.stream, character: t.character, subscriptions: t.subscriptions, destinations: t.destinations });
  }
}

export function ShowCoverage(t) {
  Text($("coverage-summary"), t ? `${t.character}: ${t.coverage.summary} (map: ${t.coverage.map})` : "no target");
  const mapped = $("coverage-mapped"), unmapped = $("coverage-unmapped"), chains = $("coverage-chains");
  mapped.textContent = "";
  unmapped.textContent = "";
  chains.textContent = "";
  if (!t) return;
  for (const [target, source] of t.coverage.mapped) Item(mapped, `${target} ← ${source}`, { joint: target, source });
  for (const j of t.coverage.unmapped) Item(unmapped, j, { joint: j });
  for (const [target, sources] of t.coverage.chains) Item(chains, `${target} ← ${sources.join(" · ")}`, { joint: target });
}

export function ShowFidelity(t, frame) {
  const list = $("fidelity-list");
  list.textContent = "";
  if (!t || !frame) return;
  const rows = [];
  frame.fidelity.forEach((d, j) => { if (d !== null) rows.push([d, t.joints[j]]); });
  rows.sort((a, b) => b[0] - a[0]);
  for (const [d, joint] of rows) {
    const li = Item(list, "", { joint, degrees: d.toFixed(1) });
    const swatch = document.createElement("span");
    swatch.className = "swatch";
    swatch.style.background = "#" + new THREE.Color(FidelityColour(d)).getHexString();
    li.appendChild(swatch);
    li.appendChild(document.createTextNode(`${joint} ${d.toFixed(1)}°`));
  }
}

// A duration in microseconds, the table's unit, in at most five digits; longer ones (a stalled or a
// replayed stage reaches seconds) marked in ms or s, so no column needs seven digits.
export function Duration(ns) {
  if (ns < 1e8) return (ns / 1000).toFixed(ns < 10000 ? 1 : 0);
  if (ns < 1e9) return `${(ns / 1e6).toFixed(0)}ms`;
  const s = ns / 1e9;
  return `${s.toFixed(s < 10 ? 2 : s < 100 ? 1 : 0)}s`;
}
// A count in at most five characters: 1234, 12.3k, 8.34M.
export function Quantity(n) {
  if (n < 10000) return String(n);
  const [unit, suffix] = n >= 1e9 ? [1e9, "G"] : n >= 1e6 ? [1e6, "M"] : [1e3, "k"];
  const v = n / unit;
  return `${v.toFixed(v < 10 ? 2 : v < 100 ? 1 : 0)}${suffix}`;
}

export function ShowStats(s) {
  const section = $("stats");
  section.dataset.uptimeNs = s.uptime_ns;
  section.dataset.framesIn = s.frames_in;
  section.dataset.framesOut = s.frames_out;
  section.dataset.subscribers = s.subscribers;
  section.dataset.outputs = s.outputs;
  const totals = $("stats-totals");
  totals.textContent = "";
  const rows = [["frames in /s", s.frames_in_per_s.toFixed(0)], ["frames out /s", s.frames_out_per_s.toFixed(0)],
                ["frames in", s.frames_in], ["frames out", s.frames_out], ["datagrams in", s.datagrams_in],
                ["subscriptions and destinations", s.subscribers], ["outputs", s.outputs], ["streams", s.streams_total],
                ["uptime s", (s.uptime_ns / 1e9).toFixed(1)]];
  for (const [k, v] of rows) {
    const tr = totals.insertRow();
    tr.dataset.row = k;
    tr.dataset.value = v;
    Text(tr.insertCell(), k);
    Text(tr.insertCell(), String(v));
  }
  const latency = $("stats-latency");
  latency.textContent = "";
  const head = latency.insertRow();
  for (const h of ["stage", "count", "p50", "p90", "p99", "max"]) Text(head.insertCell(), h);
  for (const l of s.latency) {
    const tr = latency.insertRow();
    tr.dataset.stage = l.stage;
    for (const v of [l.stage, Quantity(l.count), Duration(l.p50_ns), Duration(l.p90_ns), Duration(l.p99_ns), Duration(l.max_ns)]) {
      Text(tr.insertCell(), v);
    }
  }
  const drops = $("stats-drops");
  drops.textContent = "";
  if (s.drops.length === 0) Item(drops, "none");
  for (const d of s.drops) Item(drops, `${d.reason} ${d.count}: ${d.description}`, { reason: d.reason, count: d.count }).title = d.description;
}
