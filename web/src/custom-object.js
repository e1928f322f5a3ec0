// Your own object in place of the board (page and render worker build it alike, from the same parts):
// the meshes of a model file (model-file.js reads it in the page: glTF / GLB, STL, OBJ through
// three.js's loaders) as plain arrays, turned so the model's "forward" axis is the sensor's +x and its
// "up" axis the sensor's +z, scaled so its longest side is the UNO's length and centred on the sensor.
// The board's own meshes are hidden while it shows; the sensor axes stay.

import * as THREE from './three.js';

/** The axes a user can name as "forward" or "up" (the model file's own axes). */
export const MODEL_AXES = ['+x', '-x', '+y', '-y', '+z', '-z'];
const FIT_MM = 68.6; // the UNO's length: the object's longest side

function axisVector(name) {
  const v = new THREE.Vector3();
  v[name[1]] = name[0] === '-' ? -1 : 1;
  return v;
}

/** Whether `forward` and `up` are two model axes at right angles. */
export function validOrientation(forward, up) {
  return MODEL_AXES.includes(forward) && MODEL_AXES.includes(up) && forward[1] !== up[1];
}

/** The rotation taking the model's `forward` axis to sensor +x and its `up` axis to sensor +z. */
export function orientationQuaternion(forward, up) {
  const f = axisVector(forward);
  const u = axisVector(up);
  const side = new THREE.Vector3().crossVectors(u, f); // the model axis that becomes sensor +y
  const m = new THREE.Matrix4().set(f.x, f.y, f.z, 0, side.x, side.y, side.z, 0, u.x, u.y, u.z, 0, 0, 0, 0, 1);
  return new THREE.Quaternion().setFromRotationMatrix(m);
}

/**
 * The object for `parts` ({name, format, meshes: [{position, normal, index, colors, color, opacity}]},
 * typed arrays in the model's own frame) turned by `forward` / `up`, fitted and centred on the sensor.
 */
export function buildCustomObject(parts, { forward, up }) {
  const model = new THREE.Group();
  for (const m of parts.meshes) {
    const geometry = new THREE.BufferGeometry();
    geometry.setAttribute('position', new THREE.BufferAttribute(m.position, 3));
    if (m.index) geometry.setIndex(new THREE.BufferAttribute(m.index, 1));
    if (m.colors) geometry.setAttribute('color', new THREE.BufferAttribute(m.colors, 3));
    if (m.normal) geometry.setAttribute('normal', new THREE.BufferAttribute(m.normal, 3));
    else geometry.computeVertexNormals();
    const opacity = Math.min(1, Math.max(0, m.opacity ?? 1));
    const material = new THREE.MeshLambertMaterial({ color: new THREE.Color(...m.color), vertexColors: !!m.colors,
      transparent: opacity < 1, opacity, side: THREE.DoubleSide });
    model.add(new THREE.Mesh(geometry, material));
  }
  model.quaternion.copy(orientationQuaternion(forward, up));
  model.updateMatrixWorld(true);
  const box = new THREE.Box3().setFromObject(model);
  const size = box.getSize(new THREE.Vector3());
  const longest = Math.max(size.x, size.y, size.z);
  const scale = longest > 0 && Number.isFinite(longest) ? FIT_MM / longest : 1;
  model.scale.setScalar(scale);
  model.position.copy(box.getCenter(new THREE.Vector3()).multiplyScalar(-scale));
  const holder = new THREE.Group();
  holder.name = `your object: ${parts.name}`;
  holder.add(model);
  return holder;
}

/** Shows `object` (from buildCustomObject) on the content's board in place of its own meshes, or
 * the board again (null). The object before is disposed. */
export function setCustomObject(content, object) {
  const board = content.board;
  if (content.customObject) {
    board.remove(content.customObject);
    content.customObject.traverse((o) => {
      if (o.geometry) o.geometry.dispose();
      if (o.material) o.material.dispose();
    });
  }
  content.customObject = object;
  board.children[0].visible = object === null; // the UNO and the breakout (createBoardModel's first child)
  if (object) board.add(object);
}
