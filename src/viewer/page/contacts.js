// SPDX-License-Identifier: MIT
//
// Planted feet on the page (docs/viewer.md, Contacts): a disc on the floor under each planted foot of
// a target whose output has contacts on, where the server locked it, and under each target of a stream
// where one has contacts on a label saying whether its output has, so the same character twice, with
// contacts off and on, reads side by side. The markers belong to the figures' groups, so they move,
// scale and hide with them.
import * as THREE from "/three/build/three.module.js";

const kDiscRadius = 0.07;  // metres on screen, whatever the figure's scale
const kDiscColour = 0xffb347;
const discGeometry = new THREE.CircleBufferGeometry(kDiscRadius, 24).rotateX(-Math.PI / 2);  // flat, facing up

export class ContactMarkers {
  constructor(camera, canvas) {
    this.camera = camera;
    this.canvas = canvas;
    this.markers = [];  // { id, side, disc, figure, joints: the foot's ankle and toe }
    this.labels = [];   // { id, figure, element }
  }

  // A new scene: discs for the feet of each target with contacts on, labels where a stream has one.
  OnScene(scene, figures) {
    for (const m of this.markers) {
      m.disc.parent.remove(m.disc);
      m.disc.material.dispose();
    }
    for (const l of this.labels) l.element.remove();
    this.markers = [];
    this.labels = [];
    const withContacts = new Set(scene.targets.filter((t) => t.contacts).map((t) => t.stream));
    for (const t of scene.targets) {
      const figure = figures.get("t:" + t.id);
      if (!figure) continue;
      const item = document.querySelector(`#target-list li[data-id="${t.id}"]`);
      if (item) {
        item.dataset.contacts = t.contacts ? "on" : "off";
        if (t.contacts) item.append(", contacts on");
      }
      if (withContacts.has(t.stream)) this.AddLabel(t, figure);
      if (!t.contacts) continue;
      for (const foot of t.contacts.feet) {
        const disc = new THREE.Mesh(discGeometry, new THREE.MeshBasicMaterial({ color: kDiscColour, transparent: true, opacity: 0.8 }));
        disc.visible = false;
        figure.group.add(disc);
        this.markers.push({ id: t.id, side: foot.side, disc, figure, joints: [foot.ankle, foot.toe].filter((j) => j >= 0) });
      }
    }
  }

  AddLabel(target, figure) {
    const element = document.createElement("div");
    element.className = "contact-label";
    element.hidden = true;  // until placed under its figure
    element.dataset.id = target.id;
    element.dataset.contacts = target.contacts ? "on" : "off";
    element.textContent = `${target.character}: contacts ${target.contacts ? "on" : "off"}`;
    Object.assign(element.style, { position: "absolute", pointerEvents: "none", transform: "translate(-50%, 0)", whiteSpace: "nowrap", padding: "1px 6px",
                                   borderRadius: "3px", background: "#000a", color: target.contacts ? "#ffb347" : "#d8dbe2" });
    this.canvas.parentElement.appendChild(element);
    this.labels.push({ id: target.id, figure, element });
  }

  // Each planted foot's disc where its planted points were locked (between them when heel and toe are
  // both down), flat at the height of the foot's lowest joint as shown.
  OnFrame(message) {
    const frames = new Map(message.targets.map((t) => [t.id, t]));
    for (const m of this.markers) {
      const frame = frames.get(m.id);
      const foot = frame && frame.contacts && frame.contacts.find((f) => f.side === m.side);
      m.disc.visible = Boolean(foot && foot.planted && m.figure.p);
      if (!m.disc.visible) continue;
      const locks = [foot.heel ? foot.heel_lock : null, foot.toe ? foot.toe_lock : null].filter(Boolean);
      const x = locks.reduce((s, l) => s + l[0], 0) / locks.length, z = locks.reduce((s, l) => s + l[2], 0) / locks.length;
      const y = Math.min(...m.joints.map((j) => m.figure.p[3 * j + 1]));
      m.disc.position.set(x, y, z);
      m.disc.scale.setScalar(1 / m.figure.group.scale.x);
    }
  }

  // Each label under its figure, on screen; called as the page draws (the camera moves).
  Place() {
    const r = this.canvas.getBoundingClientRect();
    for (const l of this.labels) {
      const f = l.figure;
      l.element.hidden = !f.group.visible || !f.p;
      if (l.element.hidden) continue;
      const v = new THREE.Vector3(f.p[0], 0, f.p[2]).multiply(f.group.scale).add(f.group.position).project(this.camera);
      l.element.style.left = `${((v.x + 1) / 2) * r.width}px`;
      l.element.style.top = `${((1 - v.y) / 2) * r.height + 44}px`;  // below the figure's own label (overlay.js)
    }
  }

  // For tests: each marker with where it is and where its foot's joints are, in world metres, and the
  // labels shown.
  State() {
    const world = (object) => object.getWorldPosition(new THREE.Vector3()).toArray();
    return {
      markers: this.markers.map((m) => ({ id: m.id, side: m.side, visible: m.disc.visible && m.figure.group.visible,
                                          at: world(m.disc), joints: m.joints.map((j) => world(m.figure.spheres[j])) })),
      labels: this.labels.filter((l) => !l.element.hidden).map((l) => ({ id: l.id, text: l.element.textContent,
                                                                           x: parseFloat(l.element.style.left) })),
    };
  }
}
