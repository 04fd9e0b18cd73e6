// The map: every submap at its (easting, northing), coloured by a category; pan, zoom, hover, click.

const HIT_PX = 8;

export class MapView {
  constructor(canvas, tip, { onSelect = () => {} } = {}) {
    this.canvas = canvas;
    this.tip = tip;
    this.onSelect = onSelect;
    this.items = []; // {x, y, colour, submap}
    this.highlight = new Map(); // id -> label (query matches)
    this.marker = null; // {x, y, label}: the query's recorded position
    this.selected = null;
    this.view = { cx: 0, cy: 0, scale: 1 }; // centre in metres, pixels per metre
    this.drag = null;
    this.bind();
    new ResizeObserver(() => this.draw()).observe(canvas);
  }

  setItems(items) {
    this.items = items;
    this.fit();
  }

  setHighlights(labels, marker = null) {
    this.highlight = labels;
    this.marker = marker;
    this.draw();
  }

  fit() {
    const pts = this.items;
    const { width, height } = this.size();
    if (!pts.length || !width) {
      this.draw();
      return;
    }
    let [x0, x1, y0, y1] = [Infinity, -Infinity, Infinity, -Infinity];
    for (const p of pts) {
      x0 = Math.min(x0, p.x);
      x1 = Math.max(x1, p.x);
      y0 = Math.min(y0, p.y);
      y1 = Math.max(y1, p.y);
    }
    const span = Math.max(x1 - x0, y1 - y0, 10);
    this.view = {
      cx: (x0 + x1) / 2,
      cy: (y0 + y1) / 2,
      scale: (0.88 * Math.min(width, height)) / span,
    };
    this.draw();
  }

  /** Centre on the highlighted submaps and the marker (at least `minSpan` metres across). */
  fitHighlights(minSpan = 150) {
    const pts = this.items.filter((p) => this.highlight.has(p.submap.id));
    if (this.marker) pts.push(this.marker);
    const { width, height } = this.size();
    if (!pts.length || !width) return;
    const xs = pts.map((p) => p.x);
    const ys = pts.map((p) => p.y);
    const [x0, x1, y0, y1] = [Math.min(...xs), Math.max(...xs), Math.min(...ys), Math.max(...ys)];
    const span = Math.max(x1 - x0, y1 - y0, minSpan);
    this.view = { cx: (x0 + x1) / 2, cy: (y0 + y1) / 2, scale: (0.8 * Math.min(width, height)) / span };
    this.draw();
  }

  size() {
    return { width: this.canvas.clientWidth, height: this.canvas.clientHeight };
  }

  toScreen(x, y) {
    const { width, height } = this.size();
    const v = this.view;
    return [width / 2 + (x - v.cx) * v.scale, height / 2 - (y - v.cy) * v.scale];
  }

  nearest(sx, sy) {
    let best = null;
    let bestD = HIT_PX * HIT_PX;
    for (const p of this.items) {
      const [px, py] = this.toScreen(p.x, p.y);
      const d = (px - sx) ** 2 + (py - sy) ** 2;
      if (d <= bestD) {
        bestD = d;
        best = p;
      }
    }
    return best;
  }

  bind() {
    const c = this.canvas;
    const local = (e) => {
      const r = c.getBoundingClientRect();
      return [e.clientX - r.left, e.clientY - r.top];
    };
    c.addEventListener("mousedown", (e) => {
      const [x, y] = local(e);
      this.drag = { x, y, cx: this.view.cx, cy: this.view.cy, moved: false };
      c.classList.add("dragging");
    });
    window.addEventListener("mouseup", (e) => {
      if (!this.drag) return;
      const { moved } = this.drag;
      this.drag = null;
      c.classList.remove("dragging");
      if (!moved && e.target === c) {
        const [x, y] = local(e);
        const hit = this.nearest(x, y);
        if (hit) {
          this.selected = hit.submap.id;
          this.draw();
          this.onSelect(hit.submap);
        }
      }
    });
    c.addEventListener("mousemove", (e) => {
      const [x, y] = local(e);
      if (this.drag) {
        const dx = x - this.drag.x;
        const dy = y - this.drag.y;
        if (Math.abs(dx) + Math.abs(dy) > 3) this.drag.moved = true;
        this.view.cx = this.drag.cx - dx / this.view.scale;
        this.view.cy = this.drag.cy + dy / this.view.scale;
        this.tip.hidden = true;
        this.draw();
        return;
      }
      this.hover(x, y);
    });
    c.addEventListener("mouseleave", () => {
      this.tip.hidden = true;
    });
    c.addEventListener(
      "wheel",
      (e) => {
        e.preventDefault();
        const [x, y] = local(e);
        const { width, height } = this.size();
        const v = this.view;
        const mx = v.cx + (x - width / 2) / v.scale;
        const my = v.cy - (y - height / 2) / v.scale;
        v.scale *= Math.exp(-e.deltaY * 0.0015);
        v.cx = mx - (x - width / 2) / v.scale;
        v.cy = my + (y - height / 2) / v.scale;
        this.draw();
      },
      { passive: false },
    );
  }

  hover(x, y) {
    const hit = this.nearest(x, y);
    if (!hit) {
      this.tip.hidden = true;
      return;
    }
    const s = hit.submap;
    this.tip.textContent = `${s.id}  ·  ${s.run || "no run"}  ·  N ${s.position.northing.toFixed(1)}  E ${s.position.easting.toFixed(1)}`;
    this.tip.hidden = false;
    const { width } = this.size();
    const tipW = this.tip.offsetWidth;
    this.tip.style.left = `${Math.min(x + 12, width - tipW - 4)}px`;
    this.tip.style.top = `${y + 12}px`;
  }

  draw() {
    const c = this.canvas;
    const { width, height } = this.size();
    if (!width || !height) return;
    const dpr = window.devicePixelRatio || 1;
    if (c.width !== Math.round(width * dpr) || c.height !== Math.round(height * dpr)) {
      c.width = Math.round(width * dpr);
      c.height = Math.round(height * dpr);
    }
    const g = c.getContext("2d");
    g.setTransform(dpr, 0, 0, dpr, 0, 0);
    g.clearRect(0, 0, width, height);
    this.drawGrid(g, width, height);
    for (const p of this.items) {
      const [x, y] = this.toScreen(p.x, p.y);
      if (x < -5 || y < -5 || x > width + 5 || y > height + 5) continue;
      g.fillStyle = p.colour;
      g.beginPath();
      g.arc(x, y, 3.2, 0, 2 * Math.PI);
      g.fill();
    }
    g.lineWidth = 2;
    const placed = []; // label boxes drawn so far: move a label down until it overlaps none
    if (this.marker) {
      const [x, y] = this.toScreen(this.marker.x, this.marker.y);
      g.strokeStyle = "#111";
      g.lineWidth = 2;
      g.beginPath();
      g.moveTo(x - 7, y - 7);
      g.lineTo(x + 7, y + 7);
      g.moveTo(x + 7, y - 7);
      g.lineTo(x - 7, y + 7);
      g.stroke();
      g.fillStyle = "#111";
      g.font = "11px system-ui, sans-serif";
      g.fillText(this.marker.label, x + 9, y + 14);
      placed.push({ x: x - 8, y: y + 14, w: g.measureText(this.marker.label).width + 17 });
      placed.push({ x: x - 8, y: y + 3, w: 16 });
    }
    // rings first (they are obstacles for the labels too), then the labels
    const ringed = this.items.filter(
      (p) => this.highlight.has(p.submap.id) || p.submap.id === this.selected,
    );
    g.lineWidth = 2;
    for (const p of ringed) {
      const [x, y] = this.toScreen(p.x, p.y);
      g.strokeStyle = p.submap.id === this.selected ? "#111" : "#e03131";
      g.beginPath();
      g.arc(x, y, 7, 0, 2 * Math.PI);
      g.stroke();
      placed.push({ x: x - 8, y: y + 4, w: 16 });
    }
    g.fillStyle = "#e03131";
    g.font = "600 11px system-ui, sans-serif";
    for (const p of ringed) {
      const label = this.highlight.get(p.submap.id);
      if (label === undefined) continue;
      const [x, y] = this.toScreen(p.x, p.y);
      const w = g.measureText(label).width;
      let ly = y - 6;
      while (placed.some((b) => x + 9 < b.x + b.w && b.x < x + 9 + w && Math.abs(b.y - ly) < 12)) {
        ly += 12;
      }
      placed.push({ x: x + 9, y: ly, w });
      g.fillText(label, x + 9, ly);
    }
  }

  drawGrid(g, width, height) {
    // grid lines every 1, 2 or 5 x 10^k metres, about 80 px apart, with a scale label
    const raw = 80 / this.view.scale;
    const pow = 10 ** Math.floor(Math.log10(raw));
    const step = [1, 2, 5, 10].map((m) => m * pow).find((s) => s >= raw);
    const v = this.view;
    const x0 = v.cx - width / 2 / v.scale;
    const y0 = v.cy - height / 2 / v.scale;
    g.strokeStyle = "#e6e8ee";
    g.lineWidth = 1;
    g.beginPath();
    for (let x = Math.ceil(x0 / step) * step; x < x0 + width / v.scale; x += step) {
      const [sx] = this.toScreen(x, 0);
      g.moveTo(Math.round(sx) + 0.5, 0);
      g.lineTo(Math.round(sx) + 0.5, height);
    }
    for (let y = Math.ceil(y0 / step) * step; y < y0 + height / v.scale; y += step) {
      const [, sy] = this.toScreen(0, y);
      g.moveTo(0, Math.round(sy) + 0.5);
      g.lineTo(width, Math.round(sy) + 0.5);
    }
    g.stroke();
    // scale bar, bottom left
    const px = step * v.scale;
    g.strokeStyle = "#333";
    g.lineWidth = 2;
    g.beginPath();
    g.moveTo(12, height - 14);
    g.lineTo(12 + px, height - 14);
    g.stroke();
    g.fillStyle = "#333";
    g.font = "11px system-ui, sans-serif";
    g.fillText(`${step >= 1000 ? `${step / 1000} km` : `${step} m`}`, 14, height - 20);
    g.fillText("N ↑  (easting →)", width - 110, height - 10);
  }
}
