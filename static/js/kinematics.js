// The crane's frames from a spec and its coordinates (no DOM), as the
// contract defines them (shared/spec/crane-spec.md): the base at
// [x, y, z] with R = Rz(psi) Ry(theta) Rx(phi), each link by the modified
// (Craig) Denavit-Hartenberg transform RotX(alpha) TransX(a) RotZ(theta)
// TransZ(d), a revolute joint's q added to theta, a prismatic one's to d.
// Angles in degrees as in the JSON. Matrices are 4x4, row-major arrays.
const RAD = Math.PI / 180;
export const BASE_Q = ['x', 'y', 'z', 'psi', 'theta', 'phi'];

// a * b of two 4x4 matrices.
function mul(a, b) {
  const o = new Array(16).fill(0);
  for (let i = 0; i < 4; i++) for (let k = 0; k < 4; k++) {
    const v = a[i * 4 + k];
    if (v !== 0) for (let j = 0; j < 4; j++) o[i * 4 + j] += v * b[k * 4 + j];
  }
  return o;
}

// Rotation about x or z by deg, with a translation [tx, ty, tz].
function rotX(deg) {
  const c = Math.cos(deg * RAD), s = Math.sin(deg * RAD);
  return [1, 0, 0, 0, 0, c, -s, 0, 0, s, c, 0, 0, 0, 0, 1];
}
function rotZ(deg) {
  const c = Math.cos(deg * RAD), s = Math.sin(deg * RAD);
  return [c, -s, 0, 0, s, c, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1];
}
function trans(x, y, z) {
  return [1, 0, 0, x, 0, 1, 0, y, 0, 0, 1, z, 0, 0, 0, 1];
}

// The base's pose: exact for "large" angles, the linearised matrix of
// equation 5.2 for "small".
export function basePose(q, small = false) {
  const [x, y, z, psi, th, ph] = BASE_Q.map((k) => q[k] || 0);
  let R;
  if (small) {
    const a = psi * RAD, b = th * RAD, c = ph * RAD;
    R = [1, -a, b, a, 1, -c, -b, c, 1];
  } else {
    const cz = Math.cos(psi * RAD), sz = Math.sin(psi * RAD);
    const cy = Math.cos(th * RAD), sy = Math.sin(th * RAD);
    const cx = Math.cos(ph * RAD), sx = Math.sin(ph * RAD);
    R = [cz * cy, cz * sy * sx - sz * cx, cz * sy * cx + sz * sx,
      sz * cy, sz * sy * sx + cz * cx, sz * sy * cx - cz * sx,
      -sy, cy * sx, cy * cx];
  }
  return [R[0], R[1], R[2], x, R[3], R[4], R[5], y, R[6], R[7], R[8], z, 0, 0, 0, 1];
}

// The base's coordinates where the result has none (a rigid base stays at
// its initial pose).
export function initialBase(spec) {
  const q0 = (spec.base && spec.base.initial && spec.base.initial.q) || [];
  return Object.fromEntries(BASE_Q.map((k, i) => [k, q0[i] || 0]));
}

// The coordinates at sample i of a result: {x.., link name: value}.
export function coordsAt(spec, result, i) {
  const q = { ...initialBase(spec) };
  for (const [k, v] of Object.entries(result.q || {})) q[k] = v[i];
  return q;
}

// Frames {base, links: [{name, m}]} of the spec at coordinates q.
export function frames(spec, q) {
  const small = spec.base && spec.base.angles === 'small';
  const base = basePose(q, small);
  let m = base;
  const links = [];
  for (const l of spec.links || []) {
    const dh = l.dh || {};
    const jq = q[l.name] ?? (l.initial && l.initial.q) ?? 0;
    const th = (dh.theta || 0) + (l.joint === 'revolute' ? jq : 0);
    const d = (dh.d || 0) + (l.joint === 'prismatic' ? jq : 0);
    m = mul(m, mul(mul(rotX(dh.alpha || 0), trans(dh.a || 0, 0, 0)), mul(rotZ(th), trans(0, 0, d))));
    links.push({ name: l.name, m });
  }
  return { base, links };
}

// Point p = [x, y, z] of a frame's coordinates, in {O}.
export function apply(m, p) {
  return [0, 1, 2].map((r) => m[r * 4] * p[0] + m[r * 4 + 1] * p[1] + m[r * 4 + 2] * p[2] + m[r * 4 + 3]);
}

// The frame of link name ("base" or a link) in fr.
export function frameOf(fr, name) {
  if (name === 'base') return fr.base;
  const l = fr.links.find((x) => x.name === name);
  return l ? l.m : null;
}
