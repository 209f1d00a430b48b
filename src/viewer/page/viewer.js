// SPDX-License-Identifier: MIT
//
// The viewer's page: reads the server's scene, frame and stats messages over one WebSocket and draws
// the chosen stream's source skeleton next to (or over) its targets (figure.js), with the panel
// (panel.js) beside it. What it shows it also writes into the DOM so a test can read it.
import * as THREE from "/three/build/three.module.js";
import { OrbitControls } from "/three/examples/jsm/controls/OrbitControls.js";
import { Figure } from "/figure.js";
import { CharacterMesh } from "/mesh.js";
import { Graphs } from "/graphs.js";
import { Labels, Overlay } from "/overlay.js";
import { $, Text, Fill, ShowLists, ShowCoverage, ShowFidelity, ShowStats } from "/panel.js";
import { ContactMarkers } from "/contacts.js";
import { Timeline } from "/timeline.js";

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
const sun = new THREE.DirectionalLight(0xffffff, 0.6);
sun.position.set(2, 4, 3);
scene3.add(sun);
const labels = new Labels($("labels"));
const overlay = new Overlay($("overlay"));
const graphs = new Graphs($("graph-intervals"), $("graph-latency"), $("graph-drops"));
// Where each camera preset looks from (follow keeps the direction and tracks the figures).
const kViews = { front: [0, 0.15, 1], side: [1, 0.15, 0], top: [0, 1, 0.001] };
const contactMarkers = new ContactMarkers(camera, canvas);
let socket = null;
const timeline = new Timeline($("timeline"), (command) => { if (socket && socket.readyState === WebSocket.OPEN) socket.send(JSON.stringify(command)); });

// --- State from the server ---------------------------------------------------------------------------

let scene = { version: -1, streams: [], targets: [] };
let figures = new Map();  // "s:" + stream name or "t:" + target id -> Figure
let framesReceived = 0;
let lastFrame = null;

function SelectedStream() { return scene.streams.find((s) => s.name === $("stream-select").value) || scene.streams[0]; }
function SelectedTargets() {
  const stream = SelectedStream();
  if (!stream) return [];
  const of = scene.targets.filter((t) => t.stream === stream.name);
  const id = $("target-select").value;
  return id === "*" ? of : of.filter((t) => t.id === id);
}
function FrameOf(t) { return t && lastFrame ? lastFrame.targets.find((x) => x.id === t.id) : null; }

function OnScene(message) {
  scene = message;
  for (const f of figures.values()) f.dispose();
  figures = new Map();
  for (const t of scene.targets) t.unmappedJoints = new Set(t.coverage.unmapped.map((name) => t.joints.indexOf(name)));
  for (const s of scene.streams) figures.set("s:" + s.name, new Figure(scene3, s.name, s.joints, s.parents, s.basis, s.height, kSourceColour));
  for (const t of scene.targets) figures.set("t:" + t.id, new Figure(scene3, t.character, t.joints, t.parents, t.basis, t.height, 0x8a8f99));
  // A character whose file the viewer serves is drawn as its mesh.
  for (const x of [...scene.streams.map((s) => ["s:" + s.name, s]), ...scene.targets.map((t) => ["t:" + t.id, t])]) {
    const [key, of] = x;
    if (!of.model) continue;
    const f = figures.get(key);
    f.mesh = new CharacterMesh(f.group, of.model, of.joints, of.basis, () => ShowSkeletons());
  }
  ShowLists(scene);
  Fill($("stream-select"), scene.streams.map((s) => [s.name, s.name]), true);
  contactMarkers.OnScene(scene, figures);
  RefreshTargets();
}

function RefreshTargets() {
  const stream = SelectedStream();
  const of = stream ? scene.targets.filter((t) => t.stream === stream.name) : [];
  Fill($("target-select"), [["*", "all of this stream"], ...of.map((t) => [t.id, `${t.character} (${t.format})`])], true);
  ShowCoverage(SelectedTargets()[0]);
  Layout();
}

// Which figures show, and where: the source at the origin, targets to its right, or all at the origin.
function Layout() {
  const stream = SelectedStream();
  const shown = new Set();
  if (stream) shown.add("s:" + stream.name);
  SelectedTargets().forEach((t) => shown.add("t:" + t.id));
  const overlay = $("layout-select").value === "overlay";
  const oneHeight = $("height-toggle").checked;
  const inPlace = $("place-toggle").checked;
  const offsets = [], entries = [];
  let slot = 0;
  for (const [key, f] of figures) {
    f.group.visible = shown.has(key);
    if (!f.group.visible) continue;
    const x = overlay ? 0 : slot * kSpacing;
    f.place(new THREE.Vector3(x, 0, 0), oneHeight && f.height > 0.01 ? 1.7 / f.height : 1, inPlace);
    offsets.push(x);
    entries.push([key, f, ...LabelOf(key)]);
    ++slot;
  }
  $("canvas-status").dataset.offsets = offsets.join(",");
  labels.Set(entries);
  FrameAll(slot);
}

// A figure's label: the source's stream and character; a target's character, stream, format and delivery.
function LabelOf(key) {
  const s = key.startsWith("s:") && scene.streams.find((x) => "s:" + x.name === key);
  if (s) return [s.name, s.character ? `${s.character}, source` : "source"];
  const t = scene.targets.find((x) => "t:" + x.id === key);
  return t ? [t.character, `${t.stream} → ${t.format}, ${t.delivery}`] : [key, ""];
}

// Backs the camera off (keeping its direction) until `slots` figures side by side fit the view's width,
// looking at the middle of the row.
let framedSlots = 0;
function FrameAll(slots) {
  framedSlots = slots;
  const overlay = $("layout-select").value === "overlay";
  const row = overlay ? 0 : (Math.max(slots, 1) - 1) * kSpacing;
  const halfWidth = row / 2 + 1.0;
  const tanHalf = Math.tan((camera.fov * Math.PI) / 360);
  const distance = Math.max(3.5, halfWidth / (tanHalf * camera.aspect), 1.3 / tanHalf);
  const preset = kViews[$("camera-select").value];
  const direction = preset ? new THREE.Vector3(...preset).normalize() : camera.position.clone().sub(controls.target).normalize();
  controls.target.set(row / 2, 0.9, 0);
  camera.position.copy(controls.target).addScaledVector(direction, distance);
  controls.update();
}

// The follow preset: the camera glides after the middle of the figures shown as they walk about.
function Follow() {
  if ($("camera-select").value !== "follow") return;
  const centre = new THREE.Vector3();
  let n = 0;
  for (const f of figures.values()) {
    const d = f.group.visible ? f.Drawn() : null;
    if (!d) continue;
    centre.add(new THREE.Vector3(d.x, 0, d.z));
    ++n;
  }
  if (n === 0) return;
  centre.divideScalar(n).setY(0.9);
  const delta = centre.sub(controls.target).multiplyScalar(0.2);
  camera.position.add(delta);
  controls.target.add(delta);
  controls.update();
}

// Over a drawn mesh, the joints and bones show on demand.
function ShowSkeletons() {
  const over = $("bones-toggle").checked;
  for (const f of figures.values()) {
    f.showSkeleton(!(f.mesh && f.mesh.root) || over);
    f.showVolumes(!(f.mesh && f.mesh.root));
  }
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
    const of = scene.targets.find((x) => x.id === t.id);
    f.colourJoints(t.fidelity, of && of.unmappedJoints);
  }
  contactMarkers.OnFrame(message);
  timeline.Update(message.player);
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
  if (framesReceived % 15 === 1) ShowFidelity(SelectedTargets()[0], FrameOf(SelectedTargets()[0]));
}

// --- Connection --------------------------------------------------------------------------------------

function OnMessage(message) {
  if (message.type === "scene") OnScene(message);
  else if (message.type === "frame") OnFrame(message), graphs.Frame(performance.now());
  else if (message.type === "stats") ShowStats(message), overlay.Stats(message), graphs.Stats(message, performance.now());
}

function Connect() {
  socket = new WebSocket(`ws://${location.host}/`, "animera-viewer");
  socket.onopen = () => { document.body.dataset.connected = "yes"; Text($("connection"), `live from ${location.host}`); };
  socket.onclose = () => {
    document.body.dataset.connected = "no";
    Text($("connection"), "disconnected; retrying…");
    setTimeout(Connect, 1000);
  };
  socket.onmessage = (event) => OnMessage(JSON.parse(event.data));
}

// --- Interaction and drawing ------------------------------------------------------------------------

$("stream-select").onchange = RefreshTargets;
$("target-select").onchange = () => { ShowCoverage(SelectedTargets()[0]); Layout(); ShowFidelity(SelectedTargets()[0], FrameOf(SelectedTargets()[0])); };
$("layout-select").onchange = Layout;
$("height-toggle").onchange = Layout;
$("place-toggle").onchange = Layout;
$("bones-toggle").onchange = ShowSkeletons;
$("camera-select").onchange = () => FrameAll(framedSlots);

const raycaster = new THREE.Raycaster();
const pointer = new THREE.Vector2();
// The joint under the mouse, of the figures shown (and drawn: over a mesh, when the bones show).
function JointAt(event) {
  const r = canvas.getBoundingClientRect();
  pointer.set(((event.clientX - r.left) / r.width) * 2 - 1, -((event.clientY - r.top) / r.height) * 2 + 1);
  raycaster.setFromCamera(pointer, camera);
  const spheres = [];
  for (const f of figures.values()) if (f.group.visible) spheres.push(...f.spheres.filter((m) => m.visible));
  return raycaster.intersectObjects(spheres)[0];
}

// Mapping at a glance: a click on a target joint says what it is mapped from (the source joints, the
// chain it stands for), its fidelity, or that the map leaves it out, and draws those source joints white.
let pressedAt = null;
canvas.addEventListener("pointerdown", (event) => { pressedAt = [event.clientX, event.clientY]; });
canvas.addEventListener("click", (event) => {
  if (!pressedAt || Math.hypot(event.clientX - pressedAt[0], event.clientY - pressedAt[1]) > 4) return;  // a drag orbits
  const hit = JointAt(event);
  const key = hit && [...figures].find(([, f]) => f === hit.object.userData.figure)[0];
  const t = key && key.startsWith("t:") && scene.targets.find((x) => "t:" + x.id === key);
  if (!t) return;
  const name = t.joints[hit.object.userData.joint];
  const sources = t.coverage.mapped.filter(([target]) => target === name).map(([, source]) => source);
  const chain = t.coverage.chains.find(([target]) => target === name);
  const frame = FrameOf(t);
  const degrees = frame ? frame.fidelity[hit.object.userData.joint] : null;
  const info = $("joint-info");
  info.dataset.joint = name;
  info.dataset.sources = sources.join(",");
  info.dataset.chain = chain ? chain[1].join(",") : "";
  info.dataset.unmapped = t.coverage.unmapped.includes(name) ? "yes" : "no";
  Text(info, info.dataset.unmapped === "yes" ? `${t.character} ${name}: unmapped`
    : `${t.character} ${name} ← ${sources.join(", ")}${chain ? ` (chain ${chain[1].join(" · ")})` : ""}` +
      (degrees !== null && degrees !== undefined ? `, fidelity ${degrees.toFixed(1)}°` : ", no fidelity (an end or a branch)"));
  const source = figures.get("s:" + t.stream);
  const stream = scene.streams.find((s) => s.name === t.stream);
  if (source && stream) {
    const named = new Set([...sources, ...(chain ? chain[1] : [])]);
    source.highlight(new Set(stream.joints.map((j, i) => (named.has(j) ? i : -1)).filter((i) => i >= 0)), kSourceColour);
  }
});

canvas.addEventListener("pointermove", (event) => {
  const r = canvas.getBoundingClientRect();
  const hit = JointAt(event);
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
  labels.Place(camera, canvas);
  if (overlay.Drew()) graphs.Draw(performance.now());
  requestAnimationFrame(Draw);
}

// For tests.
window.animeraViewer = {
  // Where on the page the highest joint of the first target shown is, and its name: of the joints no
  // other joint shown is drawn within 12 px of (fingers and eyes crowd together), so a hover there
  // can only pick that one; of `only` (joint names) when given.
  JointOnScreen(only) {
    const r = canvas.getBoundingClientRect();
    const v = new THREE.Vector3();
    const onScreen = [];
    for (const [key, f] of figures) {
      if (!f.group.visible || !f.p) continue;
      f.group.updateMatrixWorld(true);
      f.spheres.forEach((m, j) => {
        m.getWorldPosition(v).project(camera);
        onScreen.push({ target: key.startsWith("t:"), figure: f, x: r.left + ((v.x + 1) / 2) * r.width, y: r.top + ((1 - v.y) / 2) * r.height, joint: f.joints[j] });
      });
    }
    const first = onScreen.find((o) => o.target);
    const alone = (o) => onScreen.every((other) => other === o || Math.hypot(other.x - o.x, other.y - o.y) > 12);
    const candidates = onScreen.filter((o) => first && o.figure === first.figure && alone(o) && (!only || only.includes(o.joint)));
    candidates.sort((a, b) => a.y - b.y);
    return candidates.length ? { x: candidates[0].x, y: candidates[0].y, joint: candidates[0].joint } : null;
  },
  Contacts() { return contactMarkers.State(); },
  // The camera's distance from what it orbits, and the direction it looks from.
  Camera() {
    const offset = camera.position.clone().sub(controls.target);
    const d = offset.length();
    return { distance: d, direction: [offset.x / d, offset.y / d, offset.z / d] };
  },
  // Each figure shown: where its joints are drawn (their centre on the floor, their height).
  Figures() { return [...figures.values()].filter((f) => f.group.visible).map((f) => f.Drawn()).filter((d) => d); },
  // The first figure shown drawn from its file, of the targets ("t") or the sources ("s"): whether its
  // mesh loaded, the screen box of its joints, and where vertex `vertex` of its skinned mesh `skin`
  // is, by three.js's skinning and by the live pose (mesh.js).
  Mesh(skin, vertex, kind = "t") {
    const f = [...figures].filter(([key]) => key.startsWith(kind + ":")).map(([, x]) => x).find((x) => x.group.visible && x.mesh);
    if (!f) return null;
    const out = { label: f.label, loaded: !!f.mesh.root, failure: f.mesh.failure, skeleton: f.bones.visible };
    if (!f.mesh.root || !f.p) return out;
    const r = canvas.getBoundingClientRect();
    const v = new THREE.Vector3();
    const screen = (a) => { v.fromArray(a).project(camera); return [r.left + ((v.x + 1) / 2) * r.width, r.top + ((1 - v.y) / 2) * r.height]; };
    f.group.updateMatrixWorld(true);
    const xs = [], ys = [];
    for (const m of f.spheres) { const [x, y] = screen(m.getWorldPosition(new THREE.Vector3()).toArray()); xs.push(x); ys.push(y); }
    out.box = [Math.min(...xs), Math.min(...ys), Math.max(...xs), Math.max(...ys)];
    out.skins = f.mesh.skins.map((m) => m.geometry.attributes.position.count);
    const at = f.mesh.Vertex(skin, vertex, f.p, f.q);
    if (at) Object.assign(out, { three: at.three, live: at.live, unmapped: at.unmapped, three_screen: screen(at.three), live_screen: screen(at.live) });
    return out;
  },
  // The last scene and frame messages, as they came.
  Scene() { return scene; },
  LastFrame() { return lastFrame; },
  // A message handled as if the server had sent it.
  Receive(message) { OnMessage(message); },
};

Connect();
Draw();
