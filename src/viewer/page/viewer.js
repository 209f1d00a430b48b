// SPDX-License-Identifier: MIT
//
// The viewer's page: reads the server's scene, frame and stats messages over one WebSocket and draws
// the chosen stream's source skeleton next to (or over) its targets. Joint positions arrive in the
// display frame (metres, Y up); the page does no kinematics. What it shows it also writes into the DOM
// (data attributes, lists) so a test can read it.
import * as THREE from "/three/build/three.module.js";
import { OrbitControls } from "/three/examples/jsm/controls/OrbitControls.js";
import { ContactMarkers } from "/contacts.js";

const $ = (id) => document.getElementById(id);
const kBackground = 0x1d2026;
const kSourceColour = 0x6fa8ff;
const kSpacing = 1.2;  // metres between skeletons side by side

// --- Scene -----------------------------------------------------------------------------------------

const canvas = $("canvas");
const renderer = new THREE.WebGLRenderer({ canvas, antialias: true, preserveDrawingBuffer: true });
renderer.setPixelRatio(window.devicePixelRatio || 1);
const scene3 = new THREE.Scene();
scene3.background = new THREE.Color(kBackground);
const camera = new THREE.PerspectiveCamera(40, 1, 0.01, 200);
camera.position.set(0, 1.2, 4.5);
const controls = new OrbitControls(camera, canvas);
controls.target.set(0, 0.9, 0);
controls.update();
scene3.add(new THREE.GridHelper(10, 20, 0x444b57, 0x30353e));
scene3.add(new THREE.HemisphereLight(0xffffff, 0x404050, 1.0));

const jointGeometry = new THREE.SphereBufferGeometry(0.018, 10, 8);
const contactMarkers = new ContactMarkers(camera, canvas);

// One drawn skeleton: a sphere per joint (hover picks them), bone lines, optional axis lines.
class Figure {
  constructor(label, joints, parents, basis, height, colour) {
    this.label = label;
    this.height = height;
    this.joints = joints;
    this.parents = parents;
    this.basis = basis.map((b) => new THREE.Vector3(b[0], b[1], b[2]));
    this.group = new THREE.Group();
    this.spheres = joints.map((name, i) => {
      const m = new THREE.Mesh(jointGeometry, new THREE.MeshLambertMaterial({ color: colour }));
      m.userData = { figure: this, joint: i };
      this.group.add(m);
      return m;
    });
    const bones = parents.filter((p) => p >= 0).length;
    this.bonePositions = new Float32Array(Math.max(bones, 1) * 6);
    const boneGeometry = new THREE.BufferGeometry();
    boneGeometry.setAttribute("position", new THREE.BufferAttribute(this.bonePositions, 3));
    this.bones = new THREE.LineSegments(boneGeometry, new THREE.LineBasicMaterial({ color: colour }));
    this.group.add(this.bones);
    this.axisPositions = new Float32Array(joints.length * 18);
    const axisColours = new Float32Array(joints.length * 18);
    const rgb = [[1, 0.25, 0.25], [0.3, 1, 0.3], [0.35, 0.5, 1]];
    for (let j = 0; j < joints.length; ++j) {
      for (let a = 0; a < 3; ++a) {
        for (let e = 0; e < 2; ++e) axisColours.set(rgb[a], j * 18 + a * 6 + e * 3);
      }
    }
    const axisGeometry = new THREE.BufferGeometry();
    axisGeometry.setAttribute("position", new THREE.BufferAttribute(this.axisPositions, 3));
    axisGeometry.setAttribute("color", new THREE.BufferAttribute(axisColours, 3));
    this.axes = new THREE.LineSegments(axisGeometry, new THREE.LineBasicMaterial({ vertexColors: THREE.VertexColors }));
    this.axes.visible = false;
    this.group.add(this.axes);
    this.p = null;
    scene3.add(this.group);
  }
  dispose() {
    scene3.remove(this.group);
    this.spheres.forEach((m) => m.material.dispose());
    this.bones.geometry.dispose();
    this.axes.geometry.dispose();
  }
  update(p, q, showAxes) {
    this.p = p;
    const n = this.joints.length;
    for (let j = 0; j < n; ++j) this.spheres[j].position.set(p[3 * j], p[3 * j + 1], p[3 * j + 2]);
    let k = 0;
    for (let j = 0; j < n; ++j) {
      const parent = this.parents[j];
      if (parent < 0) continue;
      this.bonePositions.set([p[3 * parent], p[3 * parent + 1], p[3 * parent + 2], p[3 * j], p[3 * j + 1], p[3 * j + 2]], k);
      k += 6;
    }
    this.bones.geometry.attributes.position.needsUpdate = true;
    this.bones.geometry.computeBoundingSphere();
    this.axes.visible = showAxes;
    if (showAxes) {
      const rotation = new THREE.Quaternion();
      const v = new THREE.Vector3();
      for (let j = 0; j < n; ++j) {
        rotation.set(q[4 * j], q[4 * j + 1], q[4 * j + 2], q[4 * j + 3]);
        for (let a = 0; a < 3; ++a) {
          v.copy(this.basis[a]).applyQuaternion(rotation).multiplyScalar(0.07 / this.group.scale.x);  // 7 cm on screen
          const o = j * 18 + a * 6;
          this.axisPositions.set([p[3 * j], p[3 * j + 1], p[3 * j + 2], p[3 * j] + v.x, p[3 * j + 1] + v.y, p[3 * j + 2] + v.z], o);
        }
      }
      this.axes.geometry.attributes.position.needsUpdate = true;
      this.axes.geometry.computeBoundingSphere();
    }
  }
  colourJoints(fidelity) {
    for (let j = 0; j < this.joints.length; ++j) this.spheres[j].material.color.set(FidelityColour(fidelity ? fidelity[j] : null));
  }
}

// Green within 5 degrees, through yellow at 25, red from 45; grey where no bone is measured.
function FidelityColour(degrees) {
  if (degrees === null || degrees === undefined) return 0x8a8f99;
  const t = Math.min(Math.max((degrees - 5) / 40, 0), 1);
  const c = new THREE.Color();
  c.setHSL((1 - t) * 0.33, 0.85, 0.5);
  return c.getHex();
}

// --- State from the server ---------------------------------------------------------------------------

let scene = { version: -1, streams: [], targets: [] };
let figures = new Map();  // "s:" + stream name or "t:" + target id -> Figure
let framesReceived = 0;
let lastFrame = null;

function Text(element, text) { element.textContent = text; return element; }
function Item(list, text, data) {
  const li = Text(document.createElement("li"), text);
  for (const [k, v] of Object.entries(data || {})) li.dataset[k] = v;
  list.appendChild(li);
  return li;
}
function Fill(select, options, keep) {
  const previous = keep ? select.value : "";
  select.textContent = "";
  for (const [value, label] of options) {
    const o = Text(document.createElement("option"), label);
    o.value = value;
    select.appendChild(o);
  }
  if (options.some(([v]) => v === previous)) select.value = previous;
}

function SelectedStream() { return scene.streams.find((s) => s.name === $("stream-select").value) || scene.streams[0]; }
function SelectedTargets() {
  const stream = SelectedStream();
  if (!stream) return [];
  const of = scene.targets.filter((t) => t.stream === stream.name);
  const id = $("target-select").value;
  return id === "*" ? of : of.filter((t) => t.id === id);
}

function OnScene(message) {
  scene = message;
  for (const f of figures.values()) f.dispose();
  figures = new Map();
  for (const s of scene.streams) figures.set("s:" + s.name, new Figure(s.name, s.joints, s.parents, s.basis, s.height, kSourceColour));
  for (const t of scene.targets) figures.set("t:" + t.id, new Figure(t.character, t.joints, t.parents, t.basis, t.height, 0x8a8f99));
  const streams = $("stream-list"), targets = $("target-list");
  streams.textContent = "";
  targets.textContent = "";
  for (const s of scene.streams) Item(streams, `${s.name}: ${s.character || "(unnamed)"}, ${s.joints.length} joints, ${s.axes}`, { name: s.name });
  for (const t of scene.targets) {
    Item(targets, `${t.stream} → ${t.character} (${t.format}): ${t.joints.length} joints, ${t.subscriptions} subscriptions, ${t.destinations} destinations`,
         { id: t.id, stream: t.stream, character: t.character });
  }
  Fill($("stream-select"), scene.streams.map((s) => [s.name, s.name]), true);
  contactMarkers.OnScene(scene, figures);
  RefreshTargets();
}

function RefreshTargets() {
  const stream = SelectedStream();
  const of = stream ? scene.targets.filter((t) => t.stream === stream.name) : [];
  Fill($("target-select"), [["*", "all of this stream"], ...of.map((t) => [t.id, `${t.character} (${t.format})`])], true);
  ShowCoverage();
  Layout();
}

function ShowCoverage() {
  const t = SelectedTargets()[0];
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

// Which figures show, and where: the source at the origin, targets to its right, or all at the origin.
function Layout() {
  const stream = SelectedStream();
  const shown = new Set();
  if (stream) shown.add("s:" + stream.name);
  SelectedTargets().forEach((t) => shown.add("t:" + t.id));
  const overlay = $("layout-select").value === "overlay";
  const oneHeight = $("height-toggle").checked;
  const offsets = [];
  let slot = 0;
  for (const [key, f] of figures) {
    f.group.visible = shown.has(key);
    if (!f.group.visible) continue;
    f.group.position.x = overlay ? 0 : slot * kSpacing;
    const scale = oneHeight && f.height > 0.01 ? 1.7 / f.height : 1;
    f.group.scale.setScalar(scale);
    f.spheres.forEach((m) => m.scale.setScalar(1 / scale));  // joints keep their size on screen
    offsets.push(f.group.position.x);
    ++slot;
  }
  $("canvas-status").dataset.offsets = offsets.join(",");
  FrameAll(slot);
}

// Backs the camera off (keeping its direction) until `slots` figures side by side fit the view's width.
let framedSlots = 0;
function FrameAll(slots) {
  framedSlots = slots;
  const halfWidth = (Math.max(slots, 1) - 1) * kSpacing / 2 + 1.0;
  const tanHalf = Math.tan((camera.fov * Math.PI) / 360);
  const distance = Math.max(3.5, halfWidth / (tanHalf * camera.aspect), 1.3 / tanHalf);
  const direction = camera.position.clone().sub(controls.target).normalize();
  camera.position.copy(controls.target).addScaledVector(direction, distance);
  controls.update();
}

// Keeps the visible figures' roots in the middle of the view as a capture walks about.
function Follow() {
  if (!$("follow-toggle").checked) return;
  const centre = new THREE.Vector3();
  let n = 0;
  for (const f of figures.values()) {
    if (!f.group.visible || !f.p) continue;
    centre.add(new THREE.Vector3(f.p[0], 0, f.p[2]).multiply(f.group.scale).add(f.group.position));
    ++n;
  }
  if (n === 0) return;
  centre.divideScalar(n).setY(0.9);
  const delta = centre.sub(controls.target).multiplyScalar(0.2);
  camera.position.add(delta);
  controls.target.add(delta);
  controls.update();
}

function OnFrame(message) {
  ++framesReceived;
  lastFrame = message;
  const showAxes = $("axes-toggle").checked;
  for (const s of message.streams) {
    const f = figures.get("s:" + s.name);
    if (f) f.update(s.p, s.q, showAxes);
  }
  for (const t of message.targets) {
    const f = figures.get("t:" + t.id);
    if (!f) continue;
    f.update(t.p, t.q, showAxes);
    f.colourJoints(t.fidelity);
  }
  contactMarkers.OnFrame(message);
  let withAxes = 0;
  for (const f of figures.values()) withAxes += f.group.visible && f.axes.visible ? 1 : 0;
  $("canvas-status").dataset.axisFigures = withAxes;
  const stream = SelectedStream();
  const writes = stream ? (message.streams.find((s) => s.name === stream.name) || { writes: 0 }).writes : 0;
  const counter = $("frame-counter");
  counter.dataset.count = framesReceived;
  counter.dataset.tick = message.tick;
  counter.dataset.writes = writes;
  Text(counter, `frames shown ${framesReceived}, source poses ${writes}`);
  if (framesReceived % 15 === 1) ShowFidelity(message);
}

function ShowFidelity(message) {
  const list = $("fidelity-list");
  list.textContent = "";
  const t = SelectedTargets()[0];
  const frame = t && message.targets.find((x) => x.id === t.id);
  if (!frame) return;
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

function Micros(ns) { return (ns / 1000).toFixed(ns < 10000 ? 1 : 0); }

function OnStats(s) {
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
                ["subscribers", s.subscribers], ["outputs", s.outputs], ["streams", s.streams_total],
                ["uptime s", (s.uptime_ns / 1e9).toFixed(1)]];
  for (const [k, v] of rows) {
    const tr = totals.insertRow();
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
    for (const v of [l.stage, l.count, Micros(l.p50_ns), Micros(l.p90_ns), Micros(l.p99_ns), Micros(l.max_ns)]) Text(tr.insertCell(), String(v));
  }
  const drops = $("stats-drops");
  drops.textContent = "";
  if (s.drops.length === 0) Item(drops, "none");
  for (const d of s.drops) Item(drops, `${d.reason} ${d.count}: ${d.description}`, { reason: d.reason, count: d.count }).title = d.description;
}

// --- Connection --------------------------------------------------------------------------------------

function Connect() {
  const socket = new WebSocket(`ws://${location.host}/`, "animera-viewer");
  socket.onopen = () => { document.body.dataset.connected = "yes"; Text($("connection"), `live from ${location.host}`); };
  socket.onclose = () => {
    document.body.dataset.connected = "no";
    Text($("connection"), "disconnected; retrying…");
    setTimeout(Connect, 1000);
  };
  socket.onmessage = (event) => {
    const message = JSON.parse(event.data);
    if (message.type === "scene") OnScene(message);
    else if (message.type === "frame") OnFrame(message);
    else if (message.type === "stats") OnStats(message);
  };
}

// --- Interaction and drawing ------------------------------------------------------------------------

$("stream-select").onchange = RefreshTargets;
$("target-select").onchange = () => { ShowCoverage(); Layout(); if (lastFrame) ShowFidelity(lastFrame); };
$("layout-select").onchange = Layout;
$("height-toggle").onchange = Layout;

const raycaster = new THREE.Raycaster();
const pointer = new THREE.Vector2();
canvas.addEventListener("pointermove", (event) => {
  const r = canvas.getBoundingClientRect();
  pointer.set(((event.clientX - r.left) / r.width) * 2 - 1, -((event.clientY - r.top) / r.height) * 2 + 1);
  raycaster.setFromCamera(pointer, camera);
  const spheres = [];
  for (const f of figures.values()) if (f.group.visible) spheres.push(...f.spheres);
  const hit = raycaster.intersectObjects(spheres)[0];
  const tip = $("tip");
  tip.hidden = !hit;
  if (!hit) return;
  const { figure, joint } = hit.object.userData;
  let text = `${figure.label}: ${figure.joints[joint]}`;
  const target = lastFrame && lastFrame.targets.find((t) => figures.get("t:" + t.id) === figure);
  if (target && target.fidelity[joint] !== null) text += ` (${target.fidelity[joint].toFixed(1)}°)`;
  Text(tip, text);
  tip.style.left = `${event.clientX - r.left + 12}px`;
  tip.style.top = `${event.clientY - r.top + 12}px`;
});

function Draw() {
  const w = canvas.clientWidth, h = canvas.clientHeight;
  if (canvas.width !== Math.floor(w * renderer.getPixelRatio()) || canvas.height !== Math.floor(h * renderer.getPixelRatio())) {
    renderer.setSize(w, h, false);
    camera.aspect = w / Math.max(h, 1);
    camera.updateProjectionMatrix();
    FrameAll(framedSlots);
  }
  Follow();
  contactMarkers.Place();
  renderer.render(scene3, camera);
  requestAnimationFrame(Draw);
}

// For tests: where on the page the highest joint of the first target shown is, and its name.
window.animeraViewer = {
  JointOnScreen() {
    for (const [key, f] of figures) {
      if (!key.startsWith("t:") || !f.group.visible || !f.p) continue;
      let best = 0;
      for (let j = 1; j < f.joints.length; ++j) if (f.p[3 * j + 1] > f.p[3 * best + 1]) best = j;
      const v = new THREE.Vector3();
      f.spheres[best].getWorldPosition(v).project(camera);
      const r = canvas.getBoundingClientRect();
      return { x: r.left + ((v.x + 1) / 2) * r.width, y: r.top + ((1 - v.y) / 2) * r.height, joint: f.joints[best] };
    }
    return null;
  },
  Contacts() { return contactMarkers.State(); },
  // The camera's distance from what it orbits, and the direction it looks from.
  Camera() {
    const offset = camera.position.clone().sub(controls.target);
    const d = offset.length();
    return { distance: d, direction: [offset.x / d, offset.y / d, offset.z / d] };
  },
};

Connect();
Draw();
