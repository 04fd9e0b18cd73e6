// Colours: a categorical palette for runs / maps, a perceptual ramp for attention.

const PALETTE = [
  "#1f77b4", "#e8590c", "#2b8a3e", "#c2255c", "#7048e8",
  "#8d6e63", "#d6336c", "#495057", "#a9a21a", "#1098ad",
];

export function categoryColour(index) {
  return PALETTE[index % PALETTE.length];
}

// dark violet -> blue -> teal -> green -> yellow (stops in sRGB 0..1)
const RAMP = [
  [0.27, 0.0, 0.33],
  [0.23, 0.32, 0.55],
  [0.13, 0.57, 0.55],
  [0.37, 0.79, 0.38],
  [0.99, 0.91, 0.14],
];

export function ramp(t) {
  const x = Math.min(1, Math.max(0, t)) * (RAMP.length - 1);
  const i = Math.min(RAMP.length - 2, Math.floor(x));
  const f = x - i;
  const a = RAMP[i];
  const b = RAMP[i + 1];
  return [a[0] + (b[0] - a[0]) * f, a[1] + (b[1] - a[1]) * f, a[2] + (b[2] - a[2]) * f];
}

export function rampCss() {
  const stops = RAMP.map((c, i) => {
    const [r, g, b] = c.map((v) => Math.round(v * 255));
    return `rgb(${r}, ${g}, ${b}) ${Math.round((i / (RAMP.length - 1)) * 100)}%`;
  });
  return `linear-gradient(to right, ${stops.join(", ")})`;
}

/** Per-point RGB (Float32Array, 3 per point) of `values` on the ramp, scaled to [lo, hi]. */
export function rampColours(values, lo, hi) {
  const out = new Float32Array(values.length * 3);
  const span = hi > lo ? hi - lo : 1;
  for (let i = 0; i < values.length; i++) {
    const c = ramp((values[i] - lo) / span);
    out[3 * i] = c[0];
    out[3 * i + 1] = c[1];
    out[3 * i + 2] = c[2];
  }
  return out;
}
