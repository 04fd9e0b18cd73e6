// Decode the uploaded cloud in the browser, for the overlay only: the service answers with the
// index of each kept point in the upload (attention=points), and the pose maps those points, in
// the upload's own metres, into the matched submap's frame. Formats the page cannot read here
// (PLY, PCD, LAS) are still queried; they just get no overlay of the query.

const RAW = {
  "xyz32-bin": { stride: 3, bytes: 4 },
  "kitti-bin": { stride: 4, bytes: 4 },
  "pnv-bin": { stride: 3, bytes: 8 },
};

/** The format the page will decode: the chosen one, else from the file name (npy only). */
export function localFormat(format, filename) {
  if (format) return format;
  return /\.npy$/i.test(filename || "") ? "npy" : null;
}

/** xyz as a Float32Array (3 per point), or null when the format is not one read here. */
export function decodeXyz(buffer, format) {
  if (format === "npy") return decodeNpy(buffer);
  const spec = RAW[format];
  if (!spec) return null;
  const n = Math.floor(buffer.byteLength / (spec.stride * spec.bytes));
  const view = new DataView(buffer);
  const out = new Float32Array(n * 3);
  for (let i = 0; i < n; i++) {
    for (let k = 0; k < 3; k++) {
      const at = (i * spec.stride + k) * spec.bytes;
      out[3 * i + k] = spec.bytes === 4 ? view.getFloat32(at, true) : view.getFloat64(at, true);
    }
  }
  return out;
}

function decodeNpy(buffer) {
  const bytes = new Uint8Array(buffer);
  if (bytes.length < 10 || bytes[0] !== 0x93 || String.fromCharCode(...bytes.slice(1, 6)) !== "NUMPY") {
    return null;
  }
  const view = new DataView(buffer);
  const major = bytes[6];
  const headerLen = major === 1 ? view.getUint16(8, true) : view.getUint32(8, true);
  const start = major === 1 ? 10 : 12;
  const header = new TextDecoder("latin1").decode(bytes.slice(start, start + headerLen));
  const descr = /'descr':\s*'([<>|]?)([fi])(\d)'/.exec(header);
  const shape = /'shape':\s*\((\d+),\s*(\d+)\)/.exec(header);
  if (!descr || !shape || /'fortran_order':\s*True/.test(header) || descr[1] === ">") return null;
  const [n, cols] = [Number(shape[1]), Number(shape[2])];
  const size = Number(descr[3]);
  if (cols < 3 || descr[2] !== "f" || (size !== 4 && size !== 8)) return null;
  const body = start + headerLen;
  const out = new Float32Array(n * 3);
  for (let i = 0; i < n; i++) {
    for (let k = 0; k < 3; k++) {
      const at = body + (i * cols + k) * size;
      out[3 * i + k] = size === 4 ? view.getFloat32(at, true) : view.getFloat64(at, true);
    }
  }
  return out;
}

/** The rows `index` of `xyz` (3 per point). */
export function take(xyz, index) {
  const out = new Float32Array(index.length * 3);
  for (let i = 0; i < index.length; i++) {
    const j = index[i];
    out[3 * i] = xyz[3 * j];
    out[3 * i + 1] = xyz[3 * j + 1];
    out[3 * i + 2] = xyz[3 * j + 2];
  }
  return out;
}

/** Points moved by a row-major 4x4 transform (p' = M p). */
export function transform(xyz, m) {
  const out = new Float32Array(xyz.length);
  for (let i = 0; i < xyz.length; i += 3) {
    const [x, y, z] = [xyz[i], xyz[i + 1], xyz[i + 2]];
    out[i] = m[0][0] * x + m[0][1] * y + m[0][2] * z + m[0][3];
    out[i + 1] = m[1][0] * x + m[1][1] * y + m[1][2] * z + m[1][3];
    out[i + 2] = m[2][0] * x + m[2][1] * y + m[2][2] * z + m[2][3];
  }
  return out;
}

export function flatten(rows) {
  const out = new Float32Array(rows.length * 3);
  rows.forEach((p, i) => out.set(p, 3 * i));
  return out;
}
