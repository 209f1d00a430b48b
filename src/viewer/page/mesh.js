// SPDX-License-Identifier: MIT
//
// A character drawn as its own mesh: the glTF (GLB, VRM) file the viewer serves for it, read by
// three.js's GLTFLoader with its materials, its bones posed each frame from the live joint transforms.
// The server sends each joint's world position and rotation in the display frame; the bone's world
// transform in the file's own frame is that, carried by the skeleton's basis C, with the scale its
// bind pose has there (S: an armature node scaled 0.525 scales every bone under it; world = T(p) R(q)
// C S in the figure's frame), and its local transform, which three.js composes back, follows from its
// parent's. Bones no joint names keep their own local transforms.
import * as THREE from "/three/build/three.module.js";
import { GLTFLoader } from "/three/examples/jsm/loaders/GLTFLoader.js";

function Component(attribute, index, k) { return [attribute.getX, attribute.getY, attribute.getZ, attribute.getW][k].call(attribute, index); }

export class CharacterMesh {
  // `joints`: the figure's joint names; `basis`: the skeleton's x, y, z axes in the display frame.
  constructor(group, url, joints, basis, onReady) {
    this.group = group;
    this.joints = joints;
    this.root = null;
    this.failure = "";
    const [x, y, z] = basis.map((b) => new THREE.Vector3(b[0], b[1], b[2]));
    this.basis = new THREE.Matrix4().makeBasis(x, y, z);
    if (this.basis.determinant() < 0) {  // a mirrored frame is not a rotation the bones can take
      this.failure = "a left-handed skeleton";
      return;
    }
    // The files its buffers and images name beside it, which the viewer serves under its URL.
    new GLTFLoader().setResourcePath(`${url}/`).load(url, (gltf) => {
      this.root = gltf.scene;
      // Each joint's bone's world scale in the file, before the root takes the basis.
      this.root.updateMatrixWorld(true);
      this.scales = joints.map(() => new THREE.Vector3(1, 1, 1));
      this.root.matrixAutoUpdate = false;
      this.root.matrix.copy(this.basis);
      // Names as GLTFLoader keeps them (it drops ".", ":", "/", "[" and "]" and turns spaces into "_").
      const byName = new Map(joints.map((name, j) => [THREE.PropertyBinding.sanitizeNodeName(name), j]));
      this.posed = [];  // [object, joint or -1, its world matrix in the figure's frame], parents first
      this.skins = [];
      this.root.traverse((o) => {
        if (o === this.root) return;
        const joint = o.isBone && byName.has(o.name) ? byName.get(o.name) : -1;
        if (joint >= 0) o.matrixWorld.decompose(new THREE.Vector3(), new THREE.Quaternion(), this.scales[joint]);
        this.posed.push([o, joint, new THREE.Matrix4()]);
        if (o.isSkinnedMesh) {
          o.frustumCulled = false;  // its bounds are the bind pose's, not the live one's
          this.skins.push(o);
        }
      });
      this.worlds = new Map([[this.root, this.basis]]);
      for (const [o, , world] of this.posed) this.worlds.set(o, world);
      group.add(this.root);
      onReady(this);
    }, undefined, (error) => { this.failure = String(error && error.message ? error.message : error); });
  }
  dispose() {
    if (!this.root) return;
    this.group.remove(this.root);
    this.root.traverse((o) => {
      if (o.geometry) o.geometry.dispose();
      if (o.material) [].concat(o.material).forEach((m) => m.dispose());
    });
  }
  // The world transform, in the figure's frame, a joint's live position and rotation give its bone.
  JointWorld(p, q, j, out) {
    const t = new THREE.Vector3(p[3 * j], p[3 * j + 1], p[3 * j + 2]);
    const r = new THREE.Quaternion(q[4 * j], q[4 * j + 1], q[4 * j + 2], q[4 * j + 3]);
    return out.compose(t, r, new THREE.Vector3(1, 1, 1)).multiply(this.basis).scale(this.scales[j]);
  }
  pose(p, q) {
    if (!this.root) return;
    const inverse = new THREE.Matrix4();
    for (const [o, joint, world] of this.posed) {
      const parent = this.worlds.get(o.parent);
      if (joint < 0) {
        o.updateMatrix();
        world.multiplyMatrices(parent, o.matrix);
        continue;
      }
      this.JointWorld(p, q, joint, world);
      inverse.getInverse(parent);
      new THREE.Matrix4().multiplyMatrices(inverse, world).decompose(o.position, o.quaternion, o.scale);
    }
  }
  // For tests: where vertex `index` of skinned mesh `skin` is, in the view, by three.js's own
  // skinning of the bones as posed (bone world times inverse bind matrix), and by the live joint
  // transforms themselves (T(p) R(q) C S times the file's inverse bind matrix), which share no code with
  // the posing above.
  Vertex(skin, index, p, q) {
    const mesh = this.skins[skin];
    if (!mesh || index >= mesh.geometry.attributes.position.count) return null;
    this.group.updateMatrixWorld(true);
    mesh.skeleton.update();
    const geometry = mesh.geometry;
    const v = new THREE.Vector3().fromBufferAttribute(geometry.attributes.position, index).applyMatrix4(mesh.bindMatrix);
    const skinIndex = geometry.attributes.skinIndex, skinWeight = geometry.attributes.skinWeight;
    const three = new THREE.Vector3(), live = new THREE.Vector3(), part = new THREE.Vector3();
    const m = new THREE.Matrix4();
    let unmapped = 0;
    for (let k = 0; k < 4; ++k) {
      const w = Component(skinWeight, index, k), b = Component(skinIndex, index, k);
      if (w === 0) continue;
      const bone = mesh.skeleton.bones[b], bindInverse = mesh.skeleton.boneInverses[b];
      m.multiplyMatrices(bone.matrixWorld, bindInverse);
      three.addScaledVector(part.copy(v).applyMatrix4(m), w);
      const j = this.joints.findIndex((name) => THREE.PropertyBinding.sanitizeNodeName(name) === bone.name);
      if (j < 0) { ++unmapped; continue; }
      m.multiplyMatrices(this.group.matrixWorld, this.JointWorld(p, q, j, new THREE.Matrix4())).multiply(bindInverse);
      live.addScaledVector(part.copy(v).applyMatrix4(m), w);
    }
    return { three: three.toArray(), live: live.toArray(), unmapped };
  }
}
