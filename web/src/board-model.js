// The physical model: an Arduino UNO (68.6 x 53.3 mm) carrying the Adafruit 9-DOF breakout
// (LSM303DLHC + L3GD20H, ~38 x 23 mm), plus the sensor axes x/y/z, labelled.
//
// Built in SENSOR-FRAME coordinates, millimetres, origin at the sensor (top of the breakout, centre):
//   +x  along the UNO's long edge, pointing AWAY from the USB-B / barrel-jack edge
//   +y  to the left of +x, in the board plane (the side of the digital header)
//   +z  out of the component side
// So with the identity quaternion the board lies flat, components up, sensor x pointing East.

import * as THREE from './three.js';
import { makeArrow, makeCanvas, makeTextSprite } from './primitives.js';
import { axisColourHex } from './axis-colours.js';

const UNO_L = 68.6;
const UNO_W = 53.3;
const PCB_T = 1.6;
const BO_L = 38.1;
const BO_W = 22.9;
const STANDOFF_MM = 11; // breakout held above the UNO on standoffs

const COLORS = {
  unoPcb: '#0f6aa6',
  unoSilk: '#e8f1f8',
  boPcb: '#111a2e',
  boSilk: '#dfe6f0',
  gold: '#c9a44a',
  header: 0x17191c,
  chip: 0x1b1c1f,
  metal: 0xb9bec6,
};

const matCache = new Map();
function lambert(color) {
  const key = `l${color}`;
  if (!matCache.has(key)) matCache.set(key, new THREE.MeshLambertMaterial({ color }));
  return matCache.get(key);
}

function box(parent, [sx, sy, sz], [cx, cy, cz], material) {
  const m = new THREE.Mesh(new THREE.BoxGeometry(sx, sy, sz), material);
  m.position.set(cx, cy, cz);
  parent.add(m);
  return m;
}

/** Cylinder standing along +z. */
function cylinderZ(parent, r, h, [cx, cy, cz], material, segments = 20) {
  const m = new THREE.Mesh(new THREE.CylinderGeometry(r, r, h, segments), material);
  m.rotation.x = Math.PI / 2;
  m.position.set(cx, cy, cz);
  parent.add(m);
  return m;
}

/** Many equal boxes as one InstancedMesh (pins, header holes, chip legs). */
function instancedBoxes(parent, size, positions, material) {
  const mesh = new THREE.InstancedMesh(new THREE.BoxGeometry(...size), material, positions.length);
  const m = new THREE.Matrix4();
  positions.forEach((p, i) => mesh.setMatrixAt(i, m.makeTranslation(p[0], p[1], p[2])));
  mesh.instanceMatrix.needsUpdate = true;
  parent.add(mesh);
  return mesh;
}

/** Canvas drawn in board millimetres (origin bottom-left, y up) -> texture for a box's top face. */
function silkscreenTexture(lengthMm, widthMm, pxPerMm, anisotropy, draw) {
  const canvas = makeCanvas(Math.round(lengthMm * pxPerMm), Math.round(widthMm * pxPerMm));
  // willReadFrequently: a CPU-side canvas, so the texture upload needs no GPU readback
  const g = canvas.getContext('2d', { willReadFrequently: true });
  g.setTransform(pxPerMm, 0, 0, -pxPerMm, 0, canvas.height); // mm, y up
  const text = (str, x, y, sizeMm, { align = 'center', color, bold = false, italic = false } = {}) => {
    g.save();
    g.translate(x, y);
    g.scale(1, -1);
    g.fillStyle = color;
    g.font = `${italic ? 'italic ' : ''}${bold ? 'bold ' : ''}${sizeMm}px system-ui, sans-serif`;
    g.textAlign = align;
    g.textBaseline = 'middle';
    g.fillText(str, 0, 0);
    g.restore();
  };
  draw(g, text);
  const tex = new THREE.CanvasTexture(canvas);
  tex.colorSpace = THREE.SRGBColorSpace;
  tex.anisotropy = anisotropy;
  return tex;
}

/** A PCB: a box whose top face carries the silkscreen texture. */
function pcb(parent, length, width, [cx, cy, cz], color, texture) {
  const side = lambert(new THREE.Color(color).multiplyScalar(0.7).getHex());
  const top = new THREE.MeshLambertMaterial({ map: texture });
  const bottom = lambert(new THREE.Color(color).multiplyScalar(0.8).getHex());
  // BoxGeometry material order: +x, -x, +y, -y, +z, -z
  const m = new THREE.Mesh(new THREE.BoxGeometry(length, width, PCB_T), [side, side, side, side, top, bottom]);
  m.position.set(cx, cy, cz);
  parent.add(m);
  return m;
}

function hole(g, x, y, r) {
  g.fillStyle = COLORS.gold;
  g.beginPath(); g.arc(x, y, r * 1.9, 0, 2 * Math.PI); g.fill();
  g.fillStyle = '#0a0a0a';
  g.beginPath(); g.arc(x, y, r, 0, 2 * Math.PI); g.fill();
}

// ---------------------------------------------------------------------------------------------
// Arduino UNO, in its own coordinates: origin at the PCB's bottom-left corner seen from above with
// the USB-B and barrel jack on the left (the -x edge), PCB top surface at z = 0.
// ---------------------------------------------------------------------------------------------

const PITCH = 2.54;
const HEADERS = [
  // [first pin centre x, y, pins, labels]
  { x0: 19.05, y: UNO_W - 2.54, n: 10, labels: ['SCL', 'SDA', 'AREF', 'GND', '13', '12', '~11', '~10', '~9', '8'] },
  { x0: 45.72, y: UNO_W - 2.54, n: 8, labels: ['7', '~6', '~5', '4', '~3', '2', 'TX1', 'RX0'] },
  { x0: 27.94, y: 2.54, n: 8, labels: ['', 'IOREF', 'RESET', '3V3', '5V', 'GND', 'GND', 'VIN'] },
  { x0: 50.8, y: 2.54, n: 6, labels: ['A0', 'A1', 'A2', 'A3', 'A4', 'A5'] },
];
const MOUNT_HOLES = [[14.0, 2.5], [15.3, 50.7], [66.1, 7.6], [66.1, 35.5]];

function unoTexture(anisotropy) {
  return silkscreenTexture(UNO_L, UNO_W, 14, anisotropy, (g, text) => {
    const silk = COLORS.unoSilk;
    g.fillStyle = COLORS.unoPcb;
    g.fillRect(0, 0, UNO_L, UNO_W);
    // faint traces
    g.strokeStyle = 'rgba(120, 190, 240, 0.22)';
    g.lineWidth = 0.35;
    for (let i = 0; i < 9; i++) {
      g.beginPath();
      g.moveTo(20 + i * 2.54, UNO_W - 5);
      g.lineTo(20 + i * 2.54, 34 - i * 1.2);
      g.lineTo(31 + i * 3.6, 18.5);
      g.stroke();
    }
    for (let i = 0; i < 6; i++) {
      g.beginPath();
      g.moveTo(50.8 + i * 2.54, 5);
      g.lineTo(50.8 + i * 2.54, 8.2);
      g.stroke();
    }
    // board outline
    g.strokeStyle = silk;
    g.lineWidth = 0.3;
    g.strokeRect(0.6, 0.6, UNO_L - 1.2, UNO_W - 1.2);
    for (const [x, y] of MOUNT_HOLES) hole(g, x, y, 1.6);
    // header labels
    for (const h of HEADERS) {
      h.labels.forEach((lab, i) => {
        const x = h.x0 + i * PITCH;
        const y = h.y > UNO_W / 2 ? h.y - 3.0 : h.y + 3.0;
        if (lab) text(lab, x, y, 1.25, { color: silk });
      });
    }
    text('DIGITAL (PWM~)', 43.5, UNO_W - 7.2, 2.0, { color: silk, bold: true });
    text('POWER', 37.5, 8.0, 1.9, { color: silk, bold: true });
    text('ANALOG IN', 57.2, 8.0, 1.9, { color: silk, bold: true });
    text('UNO', 58.5, 43.0, 6.5, { color: silk, bold: true, italic: true });
    text('ARDUINO', 58.5, 38.6, 2.3, { color: silk, bold: true });
    text('ICSP', 64.3, 22.0, 1.5, { color: silk });
    text('ON', 59.0, 30.5, 1.4, { color: silk });
    text('L', 23.8, 38.0, 1.4, { color: silk });
    text('TX', 23.8, 35.0, 1.4, { color: silk });
    text('RX', 23.8, 32.0, 1.4, { color: silk });
    text('RESET', 13.5, 36.6, 1.3, { color: silk });
    text('USB', 4.0, 35.6, 1.5, { color: silk });
    text('7-12V', 5.0, 14.6, 1.5, { color: silk });
  });
}

function buildUno(anisotropy) {
  const uno = new THREE.Group();
  uno.name = 'Arduino UNO';
  pcb(uno, UNO_L, UNO_W, [UNO_L / 2, UNO_W / 2, -PCB_T / 2], COLORS.unoPcb, unoTexture(anisotropy));

  // USB-B (metal, sticks out ~6 mm past the edge) and its dark opening.
  box(uno, [16, 12, 10.9], [1.8, 44.5, 5.45], lambert(COLORS.metal));
  box(uno, [0.6, 8.2, 7.2], [-6.25, 44.5, 5.6], lambert(0x222222));
  box(uno, [0.7, 4.0, 2.6], [-6.3, 44.5, 5.6], lambert(0xe9e4d8));

  // Barrel jack (black), with its round opening.
  box(uno, [14.2, 9.0, 11.0], [5.3, 7.75, 5.5], lambert(0x141414));
  const jackHole = new THREE.Mesh(new THREE.CylinderGeometry(3.2, 3.2, 0.6, 20), lambert(0x050505));
  jackHole.rotation.z = Math.PI / 2;
  jackHole.position.set(-1.85, 7.75, 6.3);
  uno.add(jackHole);
  const jackPin = new THREE.Mesh(new THREE.CylinderGeometry(1.0, 1.0, 0.8, 12), lambert(COLORS.metal));
  jackPin.rotation.z = Math.PI / 2;
  jackPin.position.set(-1.9, 7.75, 6.3);
  uno.add(jackPin);

  // Female headers: black strips with dark holes.
  const holes = [];
  for (const h of HEADERS) {
    const len = h.n * PITCH;
    const cx = h.x0 + (len - PITCH) / 2;
    box(uno, [len, 2.54, 8.5], [cx, h.y, 4.25], lambert(COLORS.header));
    for (let i = 0; i < h.n; i++) holes.push([h.x0 + i * PITCH, h.y, 8.52]);
  }
  instancedBoxes(uno, [1.0, 1.0, 0.05], holes, lambert(0x000000));

  // ATmega328P (DIP-28) with legs.
  box(uno, [35.5, 7.4, 3.4], [47.6, 13.0, 2.4], lambert(COLORS.chip));
  box(uno, [36.2, 10.0, 1.0], [47.6, 13.0, 0.5], lambert(0x2a2a2a)); // socket
  const legs = [];
  for (let i = 0; i < 14; i++) {
    const x = 47.6 - 6.5 * PITCH + i * PITCH;
    legs.push([x, 13.0 - 4.1, 1.6], [x, 13.0 + 4.1, 1.6]);
  }
  instancedBoxes(uno, [0.6, 0.9, 2.2], legs, lambert(COLORS.metal));
  const dot = cylinderZ(uno, 0.7, 0.1, [31.5, 13.0, 4.12], lambert(0x3a3a3a), 12);
  dot.name = 'pin 1 notch';

  // ICSP headers (2x3 male): near the right edge (328P) and next to the USB (16U2).
  const pins = [];
  for (const [cx, cy, rot] of [[64.3, 27.0, true], [19.5, 42.0, false]]) {
    const sz = rot ? [5.08, 7.62, 2.5] : [7.62, 5.08, 2.5];
    box(uno, sz, [cx, cy, 1.25], lambert(COLORS.header));
    for (let a = 0; a < 2; a++) {
      for (let b = 0; b < 3; b++) {
        const dx = rot ? (a - 0.5) * PITCH : (b - 1) * PITCH;
        const dy = rot ? (b - 1) * PITCH : (a - 0.5) * PITCH;
        pins.push([cx + dx, cy + dy, 4.5]);
      }
    }
  }
  instancedBoxes(uno, [0.64, 0.64, 6.0], pins, lambert(0xd4af37));

  // ATmega16U2 (USB chip), crystal, regulator, capacitors, reset button, LEDs.
  box(uno, [5.0, 5.0, 0.9], [14.5, 30.5, 0.45], lambert(COLORS.chip));
  box(uno, [10.5, 4.4, 3.6], [31.0, 26.5, 1.8], lambert(COLORS.metal)); // 16 MHz crystal (HC-49)
  box(uno, [6.5, 3.5, 2.3], [37.5, 20.5, 1.15], lambert(0x1f6fb0)); // resonator
  box(uno, [6.5, 6.8, 2.3], [18.5, 16.5, 1.15], lambert(COLORS.chip)); // 5 V regulator
  box(uno, [6.5, 2.0, 0.4], [18.5, 20.8, 0.2], lambert(COLORS.metal)); // its tab
  for (const [x, y] of [[16.6, 6.4], [23.0, 6.4]]) {
    cylinderZ(uno, 3.1, 6.5, [x, y, 3.25], lambert(0x222b3d), 20); // 47 uF electrolytics
    cylinderZ(uno, 2.9, 0.2, [x, y, 6.55], lambert(COLORS.metal), 20);
  }
  box(uno, [6.0, 6.0, 3.0], [13.5, 40.5, 1.5], lambert(COLORS.metal)); // reset button body
  cylinderZ(uno, 1.7, 1.2, [13.5, 40.5, 3.6], lambert(0x8a2020), 16); // its cap
  for (const [x, y, c] of [[59.0, 32.4, 0x55ff66], [26.0, 38.0, 0xffc844], [26.0, 35.0, 0xffc844], [26.0, 32.0, 0xffc844]]) {
    box(uno, [1.6, 0.8, 0.6], [x, y, 0.3], lambert(c));
  }
  // a few SMD passives
  const smd = [];
  for (let i = 0; i < 8; i++) smd.push([40 + (i % 4) * 3.2, 30 + Math.floor(i / 4) * 2.4, 0.3]);
  instancedBoxes(uno, [1.6, 0.8, 0.6], smd, lambert(0x5a4a3a));
  return uno;
}

// ---------------------------------------------------------------------------------------------
// Adafruit 9-DOF breakout, in sensor coordinates: centre of the PCB's top surface at (0, 0, -chip).
// ---------------------------------------------------------------------------------------------

const BO_PINS = ['VIN', '3Vo', 'GND', 'SCL', 'SDA', 'GINT', 'GRDY', 'LIN1', 'LIN2', 'LRDY'];
const BO_PIN_Y = -BO_W / 2 + 1.8;

function breakoutTexture(anisotropy) {
  return silkscreenTexture(BO_L, BO_W, 30, anisotropy, (g, text) => {
    const silk = COLORS.boSilk;
    const ox = BO_L / 2; // canvas is in PCB-corner mm; sensor (0,0) is the centre
    const oy = BO_W / 2;
    g.fillStyle = COLORS.boPcb;
    g.fillRect(0, 0, BO_L, BO_W);
    g.strokeStyle = silk;
    g.lineWidth = 0.2;
    g.strokeRect(0.5, 0.5, BO_L - 1, BO_W - 1);
    // pin row along the -y long edge, mounting holes at the +y corners
    BO_PINS.forEach((lab, i) => {
      const x = ox + (i - (BO_PINS.length - 1) / 2) * PITCH;
      hole(g, x, oy + BO_PIN_Y, 0.5);
      text(lab, x, oy + BO_PIN_Y + 2.3, 0.9, { color: silk });
    });
    hole(g, 2.5, BO_W - 2.5, 1.2);
    hole(g, BO_L - 2.5, BO_W - 2.5, 1.2);
    text('9-DOF', ox - 6.5, oy + 7.8, 2.6, { color: silk, bold: true });
    text('LSM303DLHC + L3GD20H', ox - 6.0, oy + 4.9, 1.1, { color: silk });
    // the axis diagram printed on the board: X right, Y up, Z out of the board
    const ax = BO_L - 7.5;
    const ay = oy + 3.0;
    g.strokeStyle = silk;
    g.fillStyle = silk;
    g.lineWidth = 0.3;
    const arrow = (x1, y1, x2, y2) => {
      g.beginPath(); g.moveTo(x1, y1); g.lineTo(x2, y2); g.stroke();
      const a = Math.atan2(y2 - y1, x2 - x1);
      g.beginPath();
      g.moveTo(x2, y2);
      g.lineTo(x2 - 1.0 * Math.cos(a - 0.45), y2 - 1.0 * Math.sin(a - 0.45));
      g.lineTo(x2 - 1.0 * Math.cos(a + 0.45), y2 - 1.0 * Math.sin(a + 0.45));
      g.closePath(); g.fill();
    };
    arrow(ax, ay, ax + 4.5, ay);
    arrow(ax, ay, ax, ay + 4.5);
    text('X', ax + 5.4, ay, 1.2, { color: silk, bold: true });
    text('Y', ax, ay + 5.4, 1.2, { color: silk, bold: true });
    g.beginPath(); g.arc(ax, ay, 0.8, 0, 2 * Math.PI); g.stroke();
    g.beginPath(); g.arc(ax, ay, 0.25, 0, 2 * Math.PI); g.fill();
    text('Z', ax - 1.6, ay - 1.4, 1.2, { color: silk, bold: true });
    text('adafruit', ox + 9.5, oy + 8.3, 1.3, { color: silk, italic: true });
  });
}

function buildBreakout(anisotropy) {
  const bo = new THREE.Group();
  bo.name = 'Adafruit 9-DOF';
  const chipH = 1.0;
  const top = -chipH; // PCB top surface; the chips' tops are at z = 0
  pcb(bo, BO_L, BO_W, [0, 0, top - PCB_T / 2], COLORS.boPcb, breakoutTexture(anisotropy));
  box(bo, [5.0, 3.0, chipH], [-1.0, 0.4, top + chipH / 2], lambert(COLORS.chip)).name = 'LSM303DLHC';
  box(bo, [4.0, 4.0, chipH], [5.0, 0.4, top + chipH / 2], lambert(COLORS.chip)).name = 'L3GD20H';
  box(bo, [1.6, 0.8, 0.5], [-1.0, 3.0, top + 0.25], lambert(0x5a4a3a));
  box(bo, [1.6, 0.8, 0.5], [5.0, 3.4, top + 0.25], lambert(0x5a4a3a));
  box(bo, [3.0, 1.5, 1.1], [-9.0, -3.5, top + 0.55], lambert(COLORS.chip)); // regulator
  // male header under the pin row, reaching down towards the UNO
  const bottom = top - PCB_T;
  box(bo, [BO_PINS.length * PITCH, 2.5, 2.5], [0, BO_PIN_Y, bottom - 1.25], lambert(COLORS.header));
  const pins = BO_PINS.map((_, i) => [(i - (BO_PINS.length - 1) / 2) * PITCH, BO_PIN_Y, bottom - 3.5]);
  instancedBoxes(bo, [0.64, 0.64, 7.0], pins, lambert(0xd4af37));
  // nylon standoffs under the four corners
  for (const [x, y] of [[-BO_L / 2 + 2.5, BO_W / 2 - 2.5], [BO_L / 2 - 2.5, BO_W / 2 - 2.5], [-BO_L / 2 + 2.5, -BO_W / 2 + 4.5], [BO_L / 2 - 2.5, -BO_W / 2 + 4.5]]) {
    cylinderZ(bo, 1.6, STANDOFF_MM, [x, y, bottom - STANDOFF_MM / 2], lambert(0xe8e2d0), 12);
  }
  return { group: bo, bottom };
}

// ---------------------------------------------------------------------------------------------

const MERGED_ATTRIBUTES = ['position', 'normal', 'uv', 'color'];

/** Non-indexed geometries with the same attributes -> one geometry (their vertices one after another). */
function concatGeometries(geometries) {
  const merged = new THREE.BufferGeometry();
  for (const name of MERGED_ATTRIBUTES) {
    const parts = geometries.map((g) => g.getAttribute(name));
    if (parts.some((a) => !a)) continue;
    const array = new Float32Array(parts.reduce((n, a) => n + a.array.length, 0));
    let at = 0;
    for (const a of parts) {
      array.set(a.array, at);
      at += a.array.length;
    }
    merged.setAttribute(name, new THREE.BufferAttribute(array, parts[0].itemSize));
  }
  return merged;
}

/** Vertices [start, start + count) of a non-indexed geometry, as a geometry of their own. */
function vertexRange(geometry, start, count) {
  const out = new THREE.BufferGeometry();
  for (const [name, a] of Object.entries(geometry.attributes)) {
    out.setAttribute(name, new THREE.BufferAttribute(a.array.slice(start * a.itemSize, (start + count) * a.itemSize), a.itemSize));
  }
  return out;
}

/** A 1 x 1 white texture: the plain-coloured faces' "silkscreen" (so they share the textured faces'
 * shader program). */
function whiteTexture() {
  const tex = new THREE.DataTexture(new Uint8Array([255, 255, 255, 255]), 1, 1);
  tex.colorSpace = THREE.SRGBColorSpace;
  tex.needsUpdate = true;
  return tex;
}

/**
 * Bake a static group into as few meshes as its textures allow: every plain-coloured face into one
 * mesh (on a white texel), each textured face set (the PCBs' silkscreen tops) into a mesh of its own,
 * the colours per vertex. Instances are expanded, transforms applied. All of them Lambert with vertex
 * colours and a map: one shader program. Draw calls are what costs with software WebGL (~30 for the
 * board per material, 3 this way), and so does each shader program in the first picture (its compile).
 */
function mergeByShading(root) {
  root.updateMatrixWorld(true);
  const inv = new THREE.Matrix4().copy(root.matrixWorld).invert();
  const buckets = new Map(); // key -> {material, geometries}
  const out = new THREE.Group();
  out.name = 'board meshes';
  const m = new THREE.Matrix4();
  const mi = new THREE.Matrix4();
  let white = null;
  const add = (material, geometry) => {
    for (const name of Object.keys(geometry.attributes)) if (!MERGED_ATTRIBUTES.includes(name)) geometry.deleteAttribute(name);
    const map = material.map ?? (white ??= whiteTexture());
    if (!buckets.has(map)) buckets.set(map, { material: new THREE.MeshLambertMaterial({ vertexColors: true, map }), geometries: [] });
    const n = geometry.getAttribute('position').count;
    const colours = new Float32Array(3 * n);
    for (let i = 0; i < n; i++) material.color.toArray(colours, 3 * i);
    geometry.setAttribute('color', new THREE.BufferAttribute(colours, 3));
    if (!material.map) geometry.setAttribute('uv', new THREE.BufferAttribute(new Float32Array(2 * n).fill(0.5), 2));
    buckets.get(map).geometries.push(geometry);
  };
  const placed = (geometry, matrix) => {
    const g = geometry.index ? geometry.toNonIndexed() : geometry.clone();
    return g.applyMatrix4(matrix);
  };
  root.traverse((o) => {
    if (!o.isMesh) return;
    m.multiplyMatrices(inv, o.matrixWorld);
    if (Array.isArray(o.material)) {
      // a box with a material per face (groups count index positions = vertices once de-indexed)
      const g = placed(o.geometry, m);
      for (const group of o.geometry.groups) add(o.material[group.materialIndex], vertexRange(g, group.start, group.count));
      g.dispose();
    } else if (o.isInstancedMesh) {
      for (let i = 0; i < o.count; i++) {
        o.getMatrixAt(i, mi);
        add(o.material, placed(o.geometry, mi.premultiply(m)));
      }
    } else {
      add(o.material, placed(o.geometry, m));
    }
  });
  for (const { material, geometries } of buckets.values()) {
    out.add(new THREE.Mesh(concatGeometries(geometries), material));
    for (const g of geometries) g.dispose();
  }
  return out;
}

/**
 * The board object whose quaternion is set from the wire. Children: the UNO, the breakout and the
 * sensor axes, all in sensor coordinates (see the header comment). `anisotropy`: silkscreen texture
 * filtering (1 is cheapest).
 */
export function createBoardModel({ anisotropy = 4 } = {}) {
  const board = new THREE.Group();
  board.name = 'board (sensor frame)';

  const parts = new THREE.Group();
  const { group: breakout, bottom } = buildBreakout(anisotropy);
  parts.add(breakout);
  const uno = buildUno(anisotropy);
  // Breakout centred over the UNO's middle; the UNO's PCB top surface is at the standoffs' feet.
  uno.position.set(-UNO_L / 2 - 0.5, -UNO_W / 2 + 0.5, bottom - STANDOFF_MM);
  parts.add(uno);
  board.add(mergeByShading(parts));

  const axes = new THREE.Group();
  axes.name = 'sensor axes';
  const len = 52;
  for (const [dir, color, label] of [[[1, 0, 0], axisColourHex('x'), 'x'], [[0, 1, 0], axisColourHex('y'), 'y'], [[0, 0, 1], axisColourHex('z'), 'z']]) {
    const d = new THREE.Vector3(...dir);
    const arrow = makeArrow(d, len, color, 0.9);
    arrow.position.z = 0.3;
    axes.add(arrow);
    const s = makeTextSprite(label, { color, size: 11 });
    s.position.copy(d).multiplyScalar(len + 8);
    s.position.z += 0.3;
    axes.add(s);
  }
  board.add(axes);
  return board;
}
