// Arrows and text labels (canvas-texture sprites, no font downloads), shared by the board model and
// the world axes; in the page and in the render worker (no DOM there: canvases are OffscreenCanvas).

import * as THREE from './three.js';

/** A 2D-drawable canvas of w x h pixels, in the page or in a worker. */
export function makeCanvas(w, h) {
  if (typeof OffscreenCanvas !== 'undefined') return new OffscreenCanvas(w, h);
  const canvas = document.createElement('canvas');
  canvas.width = w;
  canvas.height = h;
  return canvas;
}

const Y_AXIS = new THREE.Vector3(0, 1, 0);

/** A solid arrow from the local origin along `dir` (unit), total length `len`. */
export function makeArrow(dir, len, color, radius = 1) {
  const g = new THREE.Group();
  const mat = new THREE.MeshBasicMaterial({ color });
  const headLen = Math.min(len * 0.3, radius * 5);
  const shaft = new THREE.Mesh(new THREE.CylinderGeometry(radius, radius, len - headLen, 10), mat);
  shaft.position.y = (len - headLen) / 2;
  const head = new THREE.Mesh(new THREE.ConeGeometry(radius * 2.4, headLen, 14), mat);
  head.position.y = len - headLen / 2;
  g.add(shaft, head);
  g.quaternion.setFromUnitVectors(Y_AXIS, dir.clone().normalize());
  return g;
}

/**
 * A text label as a canvas-texture sprite (always faces the camera). `size` is its height in mm;
 * `onTop` draws it over everything (no depth test), else the board can hide it.
 */
export function makeTextSprite(text, { color = 0xffffff, size = 10, background = true, onTop = true } = {}) {
  const h = 64;
  const g0 = makeCanvas(1, 1).getContext('2d', { willReadFrequently: true });
  const font = `bold ${h * 0.62}px system-ui, sans-serif`;
  g0.font = font;
  const w = Math.max(h, Math.ceil(g0.measureText(text).width + h * 0.5));
  const canvas = makeCanvas(w, h);
  // willReadFrequently: a CPU-side canvas, so the texture upload needs no GPU readback
  const g = canvas.getContext('2d', { willReadFrequently: true });
  if (background) {
    g.fillStyle = 'rgba(13, 17, 23, 0.72)';
    const r = h / 2;
    g.beginPath();
    g.moveTo(r, 0); g.lineTo(w - r, 0); g.arc(w - r, r, r, -Math.PI / 2, Math.PI / 2);
    g.lineTo(r, h); g.arc(r, r, r, Math.PI / 2, (3 * Math.PI) / 2);
    g.fill();
  }
  g.font = font;
  g.fillStyle = `#${new THREE.Color(color).getHexString()}`;
  g.textAlign = 'center';
  g.textBaseline = 'middle';
  g.fillText(text, w / 2, h / 2 + 2);
  const tex = new THREE.CanvasTexture(canvas);
  tex.colorSpace = THREE.SRGBColorSpace;
  const sprite = new THREE.Sprite(new THREE.SpriteMaterial({ map: tex, depthTest: !onTop, transparent: true }));
  sprite.scale.set((size * w) / h, size, 1);
  sprite.renderOrder = 10;
  sprite.name = `label ${text}`;
  return sprite;
}

/**
 * A text sprite under `parent` whose text can change (set(text); null hides it): the old texture is
 * disposed when the text changes. `opts` as makeTextSprite's; `position` in the parent's frame.
 */
export class TextLabel {
  constructor(parent, position, opts) {
    this.parent = parent;
    this.position = position;
    this.opts = opts;
    this.sprite = null;
    this.text = null;
  }

  set(text) {
    if (text === this.text) return;
    this.text = text;
    if (this.sprite) {
      this.parent.remove(this.sprite);
      this.sprite.material.map.dispose();
      this.sprite.material.dispose();
      this.sprite = null;
    }
    if (text === null) return;
    this.sprite = makeTextSprite(text, this.opts);
    this.sprite.position.set(...this.position);
    this.parent.add(this.sprite);
  }
}
