// The viewer's geometry (viewer.js): which parts of a pose y are the positions and the
// orientation, a unit quaternion's rotation, the projection of 3-D points on the chosen plane and
// the fit of that plane into the workspace's SVG units. No DOM here.

// The planes a person can choose: the two coordinates shown (0-based indices into the positions).
export const PLANES = { 'x-y': [0, 1], 'x-z': [0, 2], 'y-z': [1, 2] };
const AXIS_NAMES = ['x', 'y', 'z'];
export const planeAxes = (plane) => PLANES[plane].map((i) => AXIS_NAMES[i]);

// Where a space (["R3", "S3"], a file's "space") keeps its positions and its orientation: the
// offsets of its one R3 part and its one S3 part in y, or the reason the viewer cannot draw it.
export function poseParts(space) {
  if (!Array.isArray(space) || !space.length) return { problem: 'it declares no "space" (the viewer needs R3 positions and an S3 orientation, e.g. "space": ["R3", "S3"])' };
  let offset = 0, position = null, orientation = null;
  const euclidean = [], quaternions = [];
  for (const part of space) {
    const m = /^R([0-9]+)$/.exec(part);
    if (part === 'S3') { quaternions.push(offset); offset += 4; } else if (m) { euclidean.push([offset, Number(m[1])]); offset += Number(m[1]); } else return { problem: `its space has an unknown part ${JSON.stringify(part)}` };
  }
  const name = space.join(' × ');
  if (!quaternions.length) return { problem: `its space ${name} has no orientation (S3) part: the viewer draws 3-D positions with orientations (R3 × S3)` };
  if (quaternions.length > 1) return { problem: `its space ${name} has ${quaternions.length} orientations (S3 parts): the viewer draws one` };
  const threes = euclidean.filter((e) => e[1] === 3);
  if (euclidean.length !== 1 || threes.length !== 1) return { problem: `its space ${name} is not 3-D positions with one orientation: the viewer draws R3 × S3` };
  position = threes[0][0]; orientation = quaternions[0];
  return { position, orientation, dim: offset, name };
}

// A reproduction's covariance (in the tangent space at its mean, d × d: the positions' three
// entries and the orientation's three, in the space's order) on the plane in SVG units: the two
// shown positions' 2 × 2 block through the map's Jacobian diag(s, -s) (y points down there).
export function planeCovariance(parts, plane, map, S) {
  const o = parts.position < parts.orientation ? 0 : 3, [i, j] = PLANES[plane], s2 = map.scale * map.scale;
  return [[s2 * S[o + i][o + i], -s2 * S[o + i][o + j]], [-s2 * S[o + j][o + i], s2 * S[o + j][o + j]]];
}

// R(q) for q = [qx qy qz qw], normalised (R v = q ⊗ [v, 0] ⊗ q⁻¹): its columns are the rotated
// x, y and z axes.
export function rotationOf(q) {
  const n = Math.hypot(q[0], q[1], q[2], q[3]);
  const [x, y, z, w] = q.map((v) => v / n);
  return [[1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
          [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
          [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]];
}

// The workspace's box in SVG user units (the teaching workspace's world, y up): what the view
// fits into and the grid spans.
export const WORKSPACE = Object.freeze({ x0: -1.3, x1: 1.3, y0: -0.9, y1: 0.9 });

// A frame's origin b: a constant frame's b, or a time-varying frame's first sample.
export const frameOrigin = (f) => (Array.isArray(f.b[0]) ? f.b[0] : f.b);
// Every origin of a frame: one for a constant frame, one per time for a frame moving in time.
export const frameOrigins = (f) => (Array.isArray(f.b[0]) ? f.b : [f.b]);

// A map from the plane's coordinates (u, v) to the SVG's user units (X right, Y down) that shows
// every point of `points` ([u, v] pairs) inside `box` ({x0, x1, y0, y1}, y up as the workspace's
// world) with a margin, one scale for both axes so that angles and lengths are true.
export function fitView(points, box, margin = 0.12) {
  let u0 = Infinity, u1 = -Infinity, v0 = Infinity, v1 = -Infinity;
  for (const [u, v] of points) { u0 = Math.min(u0, u); u1 = Math.max(u1, u); v0 = Math.min(v0, v); v1 = Math.max(v1, v); }
  if (!Number.isFinite(u0)) { u0 = -1; u1 = 1; v0 = -1; v1 = 1; }
  const span = Math.max(u1 - u0, v1 - v0, 1e-6);
  const du = Math.max(u1 - u0, span * 0.05), dv = Math.max(v1 - v0, span * 0.05);
  const scale = Math.min((box.x1 - box.x0) / du, (box.y1 - box.y0) / dv) * (1 - 2 * margin);
  return { scale, uc: (u0 + u1) / 2, vc: (v0 + v1) / 2, xc: (box.x0 + box.x1) / 2, yc: -(box.y0 + box.y1) / 2 };
}
// plane coordinates -> SVG user units, and back
export const toSvg = (m, u, v) => [m.xc + m.scale * (u - m.uc), m.yc - m.scale * (v - m.vc)];
export const fromSvg = (m, X, Y) => [m.uc + (X - m.xc) / m.scale, m.vc - (Y - m.yc) / m.scale];

// A grid step for `span` plane units: 1, 2 or 5 times a power of ten, giving about 4 to 10 lines.
export function gridStep(span) {
  const raw = span / 6, p = 10 ** Math.floor(Math.log10(raw));
  for (const f of [1, 2, 5, 10]) if (f * p >= raw) return f * p;
  return 10 * p;
}
