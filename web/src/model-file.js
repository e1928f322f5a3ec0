// A model file for your own object (custom-object.js), in the page: read with three.js's own loaders
// (glTF / GLB: GLTFLoader, STL: STLLoader, OBJ: OBJLoader) into plain parts the render worker can be
// sent (each mesh's triangles in the model's frame, its colour), and kept in the browser (IndexedDB)
// with its orientation for the next visit. A file that is not such a model is a one-line Error. The
// loaders (~150 kB of JavaScript, with their own imports) load with the first file of their format,
// not with the page.

import { Color, Matrix3, Mesh } from 'three';

export const MODEL_EXTENSIONS = ['.glb', '.gltf', '.stl', '.obj'];
const MAX_BYTES = 64 * 1024 * 1024;
const MAX_TRIANGLES = 2_000_000;
const DEFAULT_COLOUR = [0.75, 0.78, 0.82];

/** The format a file name says: 'gltf', 'stl' or 'obj'; null for anything else. */
export function formatOf(name) {
  const n = String(name).toLowerCase();
  if (n.endsWith('.glb') || n.endsWith('.gltf')) return 'gltf';
  if (n.endsWith('.stl')) return 'stl';
  if (n.endsWith('.obj')) return 'obj';
  return null;
}

/** The orientation a format's files usually have: glTF is +y up, facing +z; STL and OBJ (CAD) +z up, +x forward. */
export function defaultOrientation(format) {
  return format === 'gltf' ? { forward: '+z', up: '+y' } : { forward: '+x', up: '+z' };
}

function meshParts(object, format) {
  object.updateMatrixWorld(true);
  const meshes = [];
  let triangles = 0;
  object.traverse((o) => {
    if (!o.isMesh || !o.geometry?.attributes?.position) return;
    const g = o.geometry; // (indexed or not: kept as it is)
    const pos = g.attributes.position;
    const position = new Float32Array(pos.count * 3);
    const normalMatrix = new Matrix3().getNormalMatrix(o.matrixWorld);
    const e = o.matrixWorld.elements; // (the mesh's place in the file: baked in)
    for (let i = 0; i < pos.count; i++) {
      const x = pos.getX(i), y = pos.getY(i), z = pos.getZ(i);
      position[3 * i] = e[0] * x + e[4] * y + e[8] * z + e[12];
      position[3 * i + 1] = e[1] * x + e[5] * y + e[9] * z + e[13];
      position[3 * i + 2] = e[2] * x + e[6] * y + e[10] * z + e[14];
    }
    let normal = null;
    const n = g.attributes.normal;
    if (n && n.count === pos.count) { // (a zero normal, as STL files often hold: computed from the triangles instead)
      normal = new Float32Array(n.count * 3);
      const e = normalMatrix.elements;
      for (let i = 0; i < n.count; i++) {
        const x = n.getX(i), y = n.getY(i), z = n.getZ(i);
        const nx = e[0] * x + e[3] * y + e[6] * z, ny = e[1] * x + e[4] * y + e[7] * z, nz = e[2] * x + e[5] * y + e[8] * z;
        const l = Math.hypot(nx, ny, nz);
        if (!(l > 1e-6)) {
          normal = null;
          break;
        }
        normal[3 * i] = nx / l; normal[3 * i + 1] = ny / l; normal[3 * i + 2] = nz / l;
      }
    }
    const index = g.index ? Uint32Array.from(g.index.array) : null;
    const c = g.attributes.color;
    let colors = null;
    if (c && c.count === pos.count) {
      colors = new Float32Array(c.count * 3);
      for (let i = 0; i < c.count; i++) { colors[3 * i] = c.getX(i); colors[3 * i + 1] = c.getY(i); colors[3 * i + 2] = c.getZ(i); }
    }
    const material = Array.isArray(o.material) ? o.material[0] : o.material;
    // (an STL has no material: grey, or white under its vertex colours)
    const colour = format !== 'stl' && material?.color instanceof Color ? material.color.toArray() : colors ? [1, 1, 1] : DEFAULT_COLOUR;
    triangles += (index ? index.length : pos.count) / 3;
    meshes.push({ position, normal, index, colors, color: colour, opacity: material?.opacity ?? 1 });
  });
  return { meshes, triangles };
}

/**
 * The parts of model file `name` with contents `bytes` (an ArrayBuffer): {name, format, meshes,
 * triangles}. Error (one line) for a file that is no model of the formats above, or an empty one.
 */
export async function readModelFile(name, bytes) {
  const format = formatOf(name);
  if (!format) throw new Error(`"${name}" is not a model file: choose a ${MODEL_EXTENSIONS.join(', ')} file`);
  if (!(bytes instanceof ArrayBuffer) || bytes.byteLength === 0) throw new Error(`"${name}" is empty`);
  if (bytes.byteLength > MAX_BYTES) throw new Error(`"${name}" is over ${MAX_BYTES / 1024 / 1024} MB`);
  let object;
  try {
    if (format === 'gltf') {
      const { GLTFLoader } = await import('three/addons/loaders/GLTFLoader.js');
      object = (await new GLTFLoader().parseAsync(bytes, '')).scene;
    } else if (format === 'stl') {
      const { STLLoader } = await import('three/addons/loaders/STLLoader.js');
      object = new Mesh(new STLLoader().parse(bytes)); // (an STL's colour, when it has one, is in its vertex colours)
    } else {
      const { OBJLoader } = await import('three/addons/loaders/OBJLoader.js');
      object = new OBJLoader().parse(new TextDecoder().decode(bytes));
    }
  } catch (err) {
    throw new Error(`"${name}" could not be read as ${format.toUpperCase()}: ${err && err.message ? err.message : err}`);
  }
  const { meshes, triangles } = meshParts(object, format);
  if (meshes.length === 0 || triangles < 1) throw new Error(`"${name}" holds no triangles to show`);
  if (triangles > MAX_TRIANGLES) throw new Error(`"${name}" has ${Math.round(triangles)} triangles, over ${MAX_TRIANGLES}`);
  for (const m of meshes) {
    for (const v of m.position) if (!Number.isFinite(v)) throw new Error(`"${name}" has a vertex that is not a number`);
  }
  return { name, format, meshes, triangles: Math.round(triangles) };
}

// --- kept in the browser: one record {name, bytes, forward, up} in IndexedDB ---
const DB = 'imuscope';
const STORE = 'object';
const KEY = 'current';

function openDb() {
  return new Promise((resolve, reject) => {
    const req = indexedDB.open(DB, 1);
    req.onupgradeneeded = () => req.result.createObjectStore(STORE);
    req.onsuccess = () => resolve(req.result);
    req.onerror = () => reject(req.error);
  });
}

async function withStore(mode, f) {
  const db = await openDb();
  try {
    return await new Promise((resolve, reject) => {
      const tx = db.transaction(STORE, mode);
      const req = f(tx.objectStore(STORE));
      tx.oncomplete = () => resolve(req.result);
      tx.onerror = () => reject(tx.error);
    });
  } finally {
    db.close();
  }
}

/** Keeps {name, bytes, forward, up} (or forgets it: null) for the next visit. */
export function keepModel(record) {
  return withStore('readwrite', (s) => (record ? s.put(record, KEY) : s.delete(KEY)));
}

/** The kept {name, bytes, forward, up}, or undefined. */
export function keptModel() {
  return withStore('readonly', (s) => s.get(KEY));
}
