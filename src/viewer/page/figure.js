// SPDX-License-Identifier: MIT
//
// One drawn skeleton: a sphere per joint (hover picks them), bone lines, optional axis lines. Joint
// positions arrive in the display frame (metres, Y up); the figure does no kinematics.
import * as THREE from "/three/build/three.module.js";

const jointGeometry = new THREE.SphereBufferGeometry(0.018, 10, 8);
const volumeGeometry = new THREE.CylinderBufferGeometry(1, 1, 1, 10, 1);  // unit radius and length, along Y
const kUp = new THREE.Vector3(0, 1, 0);

export const kUnmappedColour = 0xc050c0;  // a target joint the map leaves out

// Green within 5 degrees, through yellow at 25, red from 45; grey where no bone is measured.
export function FidelityColour(degrees) {
  if (degrees === null || degrees === undefined) return 0x8a8f99;
  const t = Math.min(Math.max((degrees - 5) / 40, 0), 1);
  const c = new THREE.Color();
  c.setHSL((1 - t) * 0.33, 0.85, 0.5);
  return c.getHex();
}

export class Figure {
  constructor(parent, label, joints, parents, basis, height, colour) {
    this.parent = parent;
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
    // A volume along each bone, so a character without a mesh reads as a body, not as sticks.
    this.volumeMaterial = new THREE.MeshLambertMaterial({ color: colour, transparent: true, opacity: 0.55 });
    this.volumes = parents.map((parent) => {
      if (parent < 0) return null;
      const m = new THREE.Mesh(volumeGeometry, this.volumeMaterial);
      this.group.add(m);
      return m;
    });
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
    this.q = null;
    this.mesh = null;  // a CharacterMesh (mesh.js) when the character's file is drawn
    this.spot = new THREE.Vector3();  // where the figure stands, on the floor, in the view
    this.anchored = false;
    parent.add(this.group);
  }
  dispose() {
    if (this.mesh) this.mesh.dispose();
    this.parent.remove(this.group);
    this.spheres.forEach((m) => m.material.dispose());
    this.bones.geometry.dispose();
    this.axes.geometry.dispose();
    this.volumeMaterial.dispose();
  }
  // Scaled about its own centre on the floor, which stands on `spot` when anchored: figures of every
  // size then stand side by side at one depth however far each capture walks in its own units.
  // Unanchored, the figure walks about the spot scaled with it.
  place(spot, scale, anchored) {
    this.spot.copy(spot);
    this.anchored = anchored;
    this.group.scale.setScalar(scale);
    this.spheres.forEach((m) => m.scale.setScalar(1 / scale));  // joints keep their size on screen
    this.anchor();
  }
  anchor() {
    const s = this.group.scale.x;
    const c = this.anchored && this.p ? this.centre() : { x: 0, z: 0 };
    this.group.position.set(this.spot.x - s * c.x, 0, this.spot.z - s * c.z);
  }
  // The mean of the joints' positions on the floor, in the figure's own (unscaled) frame.
  centre() {
    let x = 0, z = 0;
    const n = this.joints.length;
    for (let j = 0; j < n; ++j) x += this.p[3 * j], z += this.p[3 * j + 2];
    return { x: x / Math.max(n, 1), z: z / Math.max(n, 1) };
  }
  // The joints and bones drawn or not (over a mesh they are on demand).
  showSkeleton(shown) {
    this.bones.visible = shown;
    this.spheres.forEach((m) => { m.visible = shown; });
  }
  showVolumes(shown) { this.volumesShown = shown; }
  update(p, q, showAxes) {
    this.p = p;
    this.q = q;
    if (this.mesh) this.mesh.pose(p, q);
    this.anchor();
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
    this.placeVolumes(p);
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
  // Each bone's volume from its joint's parent to the joint: a radius of 15 % of its length, at most
  // 2.5 % of the character's height (a long spine stays slim); none for co-located joints.
  placeVolumes(p) {
    const a = new THREE.Vector3(), b = new THREE.Vector3();
    const widest = 0.025 * Math.max(this.height, 0.01);
    this.volumes.forEach((m, j) => {
      if (!m) return;
      const parent = this.parents[j];
      a.set(p[3 * parent], p[3 * parent + 1], p[3 * parent + 2]);
      b.set(p[3 * j], p[3 * j + 1], p[3 * j + 2]);
      const length = a.distanceTo(b);
      m.visible = this.volumesShown !== false && length > 1e-4 * Math.max(this.height, 0.01);
      if (!m.visible) return;
      const radius = Math.min(0.15 * length, widest);
      m.position.addVectors(a, b).multiplyScalar(0.5);
      m.quaternion.setFromUnitVectors(kUp, b.sub(a).divideScalar(length));
      m.scale.set(radius, length, radius);
    });
  }
  // `unmapped`: the joints the map leaves out, marked in a colour of their own.
  colourJoints(fidelity, unmapped) {
    for (let j = 0; j < this.joints.length; ++j) {
      this.spheres[j].material.color.set(unmapped && unmapped.has(j) ? kUnmappedColour : FidelityColour(fidelity ? fidelity[j] : null));
    }
  }
  // The source figure's joints a picked target joint is mapped from, drawn white.
  highlight(joints, colour) {
    this.spheres.forEach((m, j) => m.material.color.set(joints.has(j) ? 0xffffff : colour));
  }
  // Where the joints are drawn, in the view's frame: their centre on the floor and their extent.
  Drawn() {
    if (!this.p) return null;
    this.group.updateMatrixWorld(true);  // as the next render will draw them, not as the last did
    const v = new THREE.Vector3();
    let x = 0, z = 0, low = Infinity, high = -Infinity;
    for (const m of this.spheres) {
      m.getWorldPosition(v);
      x += v.x, z += v.z;
      low = Math.min(low, v.y), high = Math.max(high, v.y);
    }
    const n = Math.max(this.spheres.length, 1);
    const volumes = this.volumes.filter((m) => m && m.visible).length;
    const unmapped = this.spheres.filter((m) => m.material.color.getHex() === kUnmappedColour).length;
    return { label: this.label, x: x / n, z: z / n, low, height: high - low, volumes, bones: this.volumes.filter((m) => m).length, unmapped };
  }
}
