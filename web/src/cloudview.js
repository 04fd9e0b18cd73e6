// A 3-D point-cloud view (three.js): layers of points, orbit controls, drawn on demand.

import {
  BufferAttribute,
  BufferGeometry,
  Color,
  ColorManagement,
  LinearSRGBColorSpace,
  PerspectiveCamera,
  Points,
  PointsMaterial,
  Scene,
  Sphere,
  Vector3,
  WebGLRenderer,
} from "three";
import { OrbitControls } from "three/addons/controls/OrbitControls.js";

ColorManagement.enabled = false; // colours are given as the sRGB values to show

export function webglAvailable() {
  try {
    const canvas = document.createElement("canvas");
    return Boolean(canvas.getContext("webgl2") || canvas.getContext("webgl"));
  } catch {
    return false;
  }
}

function overlay(parent, cls) {
  const div = document.createElement("div");
  div.className = cls;
  parent.appendChild(div);
  return div;
}

export class CloudView {
  constructor(el, empty = "nothing to show yet") {
    this.el = el;
    this.objects = [];
    this.messageEl = overlay(el, "view-message");
    this.labelEl = overlay(el, "view-label");
    this.legendEl = overlay(el, "view-legend");
    if (!webglAvailable()) {
      this.renderer = null;
      this.message("WebGL is not available in this browser: no 3-D view");
      return;
    }
    this.renderer = new WebGLRenderer({ antialias: false, preserveDrawingBuffer: true });
    this.renderer.outputColorSpace = LinearSRGBColorSpace;
    this.renderer.setPixelRatio(Math.min(2, window.devicePixelRatio || 1));
    el.insertBefore(this.renderer.domElement, el.firstChild);
    this.scene = new Scene();
    this.scene.background = new Color(0x12151c);
    this.camera = new PerspectiveCamera(45, 1, 0.01, 1e5);
    this.camera.up.set(0, 0, 1); // LiDAR clouds: z up
    this.controls = new OrbitControls(this.camera, this.renderer.domElement);
    this.controls.addEventListener("change", () => this.render());
    new ResizeObserver(() => this.resize()).observe(el);
    this.message(empty);
  }

  message(text) {
    this.messageEl.textContent = text || "";
    this.messageEl.hidden = !text;
  }

  resize() {
    const w = this.el.clientWidth;
    const h = this.el.clientHeight;
    if (!this.renderer || !w || !h) return;
    this.renderer.setSize(w, h, false);
    this.camera.aspect = w / h;
    this.camera.updateProjectionMatrix();
    this.render();
  }

  render() {
    if (this.renderer) this.renderer.render(this.scene, this.camera);
  }

  clear() {
    for (const o of this.objects) {
      this.scene.remove(o);
      o.geometry.dispose();
      o.material.dispose();
    }
    this.objects = [];
    this.labelEl.textContent = "";
    this.legendEl.replaceChildren();
  }

  /**
   * Show `layers`: [{positions: Float32Array (3 per point), colours?: Float32Array, colour?: css,
   * size?: px, name?: legend text}], with a `label` in the corner.
   */
  show(layers, label = "") {
    if (!this.renderer) return;
    this.clear();
    this.message("");
    for (const layer of layers) {
      const geometry = new BufferGeometry();
      geometry.setAttribute("position", new BufferAttribute(layer.positions, 3));
      const material = new PointsMaterial({ size: layer.size || 2, sizeAttenuation: false });
      if (layer.colours) {
        geometry.setAttribute("color", new BufferAttribute(layer.colours, 3));
        material.vertexColors = true;
      } else {
        material.color = new Color(layer.colour || "#cfd6e4");
      }
      const points = new Points(geometry, material);
      this.scene.add(points);
      this.objects.push(points);
      if (layer.name) {
        const item = document.createElement("span");
        const dot = document.createElement("i");
        dot.className = "swatch";
        dot.style.background = layer.colour || "#cfd6e4";
        item.append(dot, ` ${layer.name}`);
        this.legendEl.appendChild(item);
      }
    }
    this.labelEl.textContent = label;
    this.fit();
  }

  fit() {
    if (!this.renderer || !this.objects.length) return;
    const sphere = new Sphere();
    const all = this.objects.map((o) => {
      o.geometry.computeBoundingSphere();
      return o.geometry.boundingSphere;
    });
    sphere.copy(all[0]);
    for (const s of all.slice(1)) sphere.union(s);
    const r = Math.max(sphere.radius, 1e-3);
    const c = sphere.center;
    // far enough that the sphere fits the narrower of the two fields of view
    const aspect = this.el.clientWidth / Math.max(1, this.el.clientHeight) || 1;
    const vHalf = (this.camera.fov * Math.PI) / 360;
    const half = Math.min(vHalf, Math.atan(Math.tan(vHalf) * aspect));
    const distance = r / Math.sin(half);
    // from the south-west, looking down at about 40 degrees
    const dir = new Vector3(-0.45, -0.75, 0.7).normalize();
    this.camera.position.copy(c).addScaledVector(dir, distance);
    this.camera.near = r / 200;
    this.camera.far = r * 50;
    this.camera.updateProjectionMatrix();
    this.controls.target.copy(c);
    this.controls.update();
    this.resize();
  }
}
