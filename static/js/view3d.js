// The interactive 3D view (three.js, vendored in static/vendor/three):
// the crane of a run posed from its result at any output time, with orbit
// and zoom, the views of the service's pictures (iso, side, front, top),
// play/pause, a time slider, playback speed and an exaggeration of the
// base's motion and the support deflections (so that a 70 mm sag and a
// 1.2 degree tilt show). The slider is the shared time cursor: moving it
// moves every chart's cursor, and a chart's click moves the crane. When the
// service serves the run as glTF (scene.glb), that scene is what is shown,
// played by its own animation. Without WebGL, the service's video.
import * as THREE from '../vendor/three/three.module.js';
import { OrbitControls } from '../vendor/three/addons/controls/OrbitControls.js';
import { GLTFLoader } from '../vendor/three/addons/loaders/GLTFLoader.js';
import { frames, coordsAt, apply, frameOf, initialBase, BASE_Q } from './kinematics.js';
import { onCursor, setCursor, cursorTime, nearestIndex } from './cursor.js';
import { fmtT } from './format.js';
import * as api from './api.js';

const VIEWS = { iso: [1, -1.2, 0.8], side: [0, -1, 0.05], front: [1, 0, 0.05], top: [0, -0.001, 1] };
const SPEEDS = [0.25, 0.5, 1, 2, 4];

// Creates an element with attributes and text.
function el(tag, attrs = {}, text) {
  const e = document.createElement(tag);
  for (const [k, v] of Object.entries(attrs)) e.setAttribute(k, v);
  if (text !== undefined) e.textContent = text;
  return e;
}

// Is WebGL there (and not switched off)?
export function hasWebGL() {
  try {
    const c = document.createElement('canvas');
    return Boolean(c.getContext('webgl2') || c.getContext('webgl'));
  } catch (e) {
    return false;
  }
}

// A cylinder mesh from a to b (three.js vectors) of radius r.
function bar(a, b, r, mat) {
  const g = new THREE.CylinderGeometry(r, r, 1, 12);
  const m = new THREE.Mesh(g, mat);
  m.userData.r = r;
  place(m, a, b);
  return m;
}

// Moves bar m to run from a to b.
function place(m, a, b) {
  const d = new THREE.Vector3().subVectors(b, a);
  const len = Math.max(d.length(), 1e-6);
  m.position.copy(a).addScaledVector(d, 0.5);
  m.scale.set(1, len, 1);
  m.quaternion.setFromUnitVectors(new THREE.Vector3(0, 1, 0), d.multiplyScalar(1 / len));
}

const V = (p) => new THREE.Vector3(p[0], p[1], p[2]);

// The crane of spec as meshes posed by coordinates: base plate, SDE
// posts, a bar per link from its frame's origin to the next, a sphere per
// tracked point and per load.
function craneScene(spec) {
  const g = new THREE.Group();
  const steel = new THREE.MeshStandardMaterial({ color: 0xe69f00, metalness: 0.2, roughness: 0.6 });
  const dark = new THREE.MeshStandardMaterial({ color: 0x34495e, roughness: 0.8 });
  const spring = new THREE.MeshStandardMaterial({ color: 0x0072b2 });
  const pointMat = new THREE.MeshStandardMaterial({ color: 0xd55e00 });
  const loadMat = new THREE.MeshStandardMaterial({ color: 0x009e73 });
  const sdes = (spec.base && spec.base.sdes) || [];
  const xs = sdes.map((e) => e.at[0]), ys = sdes.map((e) => e.at[1]);
  const size = xs.length ? [Math.max(...xs) - Math.min(...xs) + 0.6, Math.max(...ys) - Math.min(...ys) + 0.6] : [2, 2];
  const center = xs.length ? [(Math.max(...xs) + Math.min(...xs)) / 2, (Math.max(...ys) + Math.min(...ys)) / 2, sdes[0].at[2]] : [0, 0, 0];
  const plate = new THREE.Mesh(new THREE.BoxGeometry(size[0], size[1], 0.25), dark);
  const links = (spec.links || []).map(() => bar(new THREE.Vector3(), new THREE.Vector3(0, 0, 1), 0.09, steel));
  const joints = (spec.links || []).map(() => new THREE.Mesh(new THREE.SphereGeometry(0.14, 16, 12), steel));
  const posts = sdes.map(() => bar(new THREE.Vector3(), new THREE.Vector3(0, 0, 1), 0.07, spring));
  const points = (spec.points || []).map(() => new THREE.Mesh(new THREE.SphereGeometry(0.08, 12, 8), pointMat));
  const loads = (spec.loads || []).map((l) => new THREE.Mesh(new THREE.SphereGeometry(0.1 + 0.04 * Math.cbrt(l.mass || 1), 16, 12), loadMat));
  g.add(plate, ...links, ...joints, ...posts, ...points, ...loads);
  const q0 = initialBase(spec);
  const f0 = frames(spec, q0);
  // where each SDE's post stands: below its location in the initial pose
  const feet = sdes.map((e) => apply(f0.base, [e.at[0], e.at[1], e.at[2] - 0.6]));
  const pointPos = (fr, p) => {
    const m = frameOf(fr, p.link);
    if (!m) return null;
    const at = p.at === 'com' ? ((spec.links || []).find((l) => l.name === p.link) || {}).com || [0, 0, 0] : p.at;
    return apply(m, at);
  };
  return {
    group: g,
    // poses the crane; returns the tracked points' positions by name
    pose(q) {
      const fr = frames(spec, q);
      const b = fr.base;
      plate.position.copy(V(apply(b, center)));
      plate.quaternion.setFromRotationMatrix(new THREE.Matrix4().set(b[0], b[1], b[2], 0, b[4], b[5], b[6], 0, b[8], b[9], b[10], 0, 0, 0, 0, 1));
      let prev = V(apply(b, [0, 0, 0]));
      fr.links.forEach((l, i) => {
        const o = V(apply(l.m, [0, 0, 0]));
        place(links[i], prev, o);
        joints[i].position.copy(o);
        prev = o;
      });
      sdes.forEach((e, i) => place(posts[i], V(feet[i]), V(apply(b, e.at))));
      const out = {};
      (spec.points || []).forEach((p, i) => {
        const r = pointPos(fr, p);
        if (r) { points[i].position.copy(V(r)); out[p.name] = r; }
      });
      (spec.loads || []).forEach((l, i) => {
        const p = (spec.points || []).find((x) => x.name === l.point);
        const r = p && pointPos(fr, p);
        if (r) loads[i].position.copy(V(r));
      });
      return out;
    },
  };
}

// The WebGL stage: renderer, camera, lights, ground, orbit controls.
function stage(box, label) {
  const renderer = new THREE.WebGLRenderer({ antialias: true, preserveDrawingBuffer: true });
  renderer.setPixelRatio(Math.min(window.devicePixelRatio || 1, 2));
  const canvas = renderer.domElement;
  canvas.setAttribute('role', 'img');
  canvas.setAttribute('aria-label', label);
  canvas.tabIndex = 0;
  canvas.className = 'view3d-canvas';
  box.append(canvas);
  const scene = new THREE.Scene();
  scene.background = new THREE.Color(0xf4f5f7);
  THREE.Object3D.DEFAULT_UP.set(0, 0, 1);
  const camera = new THREE.PerspectiveCamera(40, 4 / 3, 0.1, 500);
  camera.up.set(0, 0, 1);
  scene.add(new THREE.HemisphereLight(0xffffff, 0x8899aa, 1.6));
  const sun = new THREE.DirectionalLight(0xffffff, 1.6);
  sun.position.set(10, -12, 20);
  scene.add(sun);
  const grid = new THREE.GridHelper(30, 30, 0x9aa3b0, 0xd5d9e0);
  grid.rotation.x = Math.PI / 2;
  grid.position.z = -1.3;
  scene.add(grid);
  const controls = new OrbitControls(camera, canvas);
  controls.target.set(3, 0, 1);
  const resize = () => {
    const w = Math.max(200, box.clientWidth || 640), h = Math.round(w * 0.62);
    renderer.setSize(w, h, false);
    camera.aspect = w / h;
    camera.updateProjectionMatrix();
  };
  const render = () => renderer.render(scene, camera);
  controls.addEventListener('change', render);
  const view = (name, dist = 17) => {
    const d = new THREE.Vector3(...VIEWS[name]).normalize().multiplyScalar(dist);
    camera.position.copy(controls.target).add(d);
    camera.lookAt(controls.target);
    controls.update();
    render();
  };
  resize();
  new ResizeObserver(() => { resize(); render(); }).observe(box);
  return { renderer, scene, camera, controls, render, view, canvas };
}

// The 3D view of run r in box: controls above the canvas; returns
// {setTime(t), stop()}.
export async function view3d(box, r) {
  box.replaceChildren();
  const res = r.result, spec = r.spec;
  if (!hasWebGL()) return videoFallback(box, r);
  const bar1 = el('div', { class: 'view3d-controls' });
  const play = el('button', { type: 'button', id: 'v3-play', 'aria-pressed': 'false' }, 'Play');
  const slider = el('input', { type: 'range', id: 'v3-time', min: '0', max: String(res.t.length - 1), step: '1', value: '0' });
  const sl = el('label', { for: 'v3-time' }, 'Time');
  const clock = el('output', { id: 'v3-clock', for: 'v3-time' }, 't = 0.000 s');
  const speed = el('select', { id: 'v3-speed' });
  for (const s of SPEEDS) speed.append(Object.assign(el('option', { value: String(s) }, `${s}×`), { selected: s === 1 }));
  const spl = el('label', { for: 'v3-speed' }, 'Speed');
  const ex = el('input', { type: 'number', id: 'v3-exag', min: '1', max: '200', step: '1', value: '1', inputmode: 'decimal' });
  const exl = el('label', { for: 'v3-exag' }, 'Exaggerate base motion ×');
  const views = el('span', { class: 'view3d-views', role: 'group', 'aria-label': 'Views' });
  for (const v of Object.keys(VIEWS)) views.append(el('button', { type: 'button', 'data-view': v }, v));
  bar1.append(play, sl, slider, clock, spl, speed, exl, ex, views);
  const canvasBox = el('div', { class: 'view3d-stage' });
  const note = el('p', { class: 'muted view3d-note' });
  box.append(bar1, canvasBox, note);
  const st = stage(canvasBox, `3D view of ${r.label}: drag to orbit, wheel to zoom`);
  let setPose, glb = null;
  const sceneUrl = r.id && await api.hasRoute('/api/v1/simulations/{id}/scene.glb') ? api.href(`/api/v1/simulations/${r.id}/scene.glb`) : null;
  if (sceneUrl) {
    glb = await loadGlb(st, sceneUrl).catch(() => null);
  }
  if (glb) {
    box.dataset.source = 'glb';
    note.textContent = 'The service\'s glTF scene of this run (scene.glb), played by its animation; exaggeration asks the service for the scene again.';
    setPose = (i) => {
      glb.mixer.setTime(res.t[i]);
      glb.root.updateMatrixWorld(true);
      const out = {};
      for (const p of spec.points || []) {
        const n = glb.root.getObjectByName(THREE.PropertyBinding.sanitizeNodeName(`point ${p.name}`));
        if (n) out[p.name] = n.getWorldPosition(new THREE.Vector3()).toArray();
      }
      return out;
    };
    let timer = 0;
    ex.addEventListener('input', () => {
      clearTimeout(timer);
      timer = setTimeout(async () => {
        const k = Number(ex.value) || 1;
        const next = await loadGlb(st, `${sceneUrl}${k === 1 ? '' : `?exaggerate=${k}`}`).catch(() => null);
        if (!next) return;
        st.scene.remove(glb.root);
        glb = next;
        show(idx, true);
      }, 400);
    });
  } else {
    box.dataset.source = 'result';
    const crane = craneScene(spec);
    st.scene.add(crane.group);
    const q0 = initialBase(spec);
    setPose = (i) => {
      const q = coordsAt(spec, res, i);
      const k = Number(ex.value) || 1;
      // the base's translation and rotation from its initial pose, k times
      for (const c of BASE_Q) q[c] = q0[c] + k * (q[c] - q0[c]);
      return crane.pose(q);
    };
    note.textContent = 'The crane posed from the result\'s coordinates at each output time (links as bars between their frames, tracked points red, the load green).';
  }
  const me = {};
  let idx = 0, playing = false, last = 0, simT = 0;
  const show = (i, fromCursor) => {
    idx = Math.max(0, Math.min(res.t.length - 1, i));
    const pts = setPose(idx);
    slider.value = String(idx);
    clock.textContent = `t = ${fmtT(res.t[idx])} s`;
    box.dataset.t = String(res.t[idx]);
    box.dataset.points = JSON.stringify(pts);
    st.render();
    if (!fromCursor) setCursor(res.t[idx], me);
  };
  const stopCursor = onCursor((t, src) => {
    if (!box.isConnected) { stopCursor(); return; }
    if (src !== me) show(nearestIndex(res.t, t), true);
  });
  slider.addEventListener('input', () => show(Number(slider.value)));
  if (!glb) ex.addEventListener('input', () => show(idx, true));
  for (const b of views.querySelectorAll('button')) b.addEventListener('click', () => st.view(b.dataset.view));
  const tick = (now) => {
    if (!playing || !box.isConnected) return;
    simT += ((now - last) / 1000) * Number(speed.value);
    last = now;
    const tEnd = res.t[res.t.length - 1];
    if (simT > tEnd) simT = 0;
    show(nearestIndex(res.t, simT));
    requestAnimationFrame(tick);
  };
  play.addEventListener('click', () => {
    playing = !playing;
    play.textContent = playing ? 'Pause' : 'Play';
    play.setAttribute('aria-pressed', String(playing));
    if (playing) { simT = res.t[idx]; last = performance.now(); requestAnimationFrame(tick); }
  });
  st.view('iso');
  // opened at the shared cursor's time, where one is set
  const t = cursorTime();
  show(t === null ? 0 : nearestIndex(res.t, t), true);
  return { stop: () => { playing = false; } };
}

// Loads a glb into the stage; {mixer} playing its first animation.
async function loadGlb(st, url) {
  const gltf = await new GLTFLoader().loadAsync(url);
  // the file turns {O}'s z-up into glTF's y-up at its root node; this
  // stage is z-up already
  for (const n of gltf.scene.children) if (/z.up/.test(n.name)) n.quaternion.identity();
  st.scene.add(gltf.scene);
  const mixer = new THREE.AnimationMixer(gltf.scene);
  if (gltf.animations[0]) mixer.clipAction(gltf.animations[0]).play();
  return { mixer, root: gltf.scene };
}

// Without WebGL: the service's video of the run, where it has one.
async function videoFallback(box, r) {
  if (r.id && await api.hasRoute('/api/v1/simulations/{id}/animation.mp4')) {
    const v = el('video', { src: api.href(`/api/v1/simulations/${r.id}/animation.mp4`), controls: '', muted: '', playsinline: '',
      id: 'v3-video', 'aria-label': `Video of the manoeuvre of ${r.label}` });
    box.append(el('p', { class: 'muted' }, 'This browser has no WebGL: the service\'s video of the run.'), v);
    v.addEventListener('timeupdate', () => setCursor(v.currentTime, v));
    return { stop: () => v.pause() };
  }
  box.append(el('p', { class: 'error-text' }, 'This browser has no WebGL, and this service draws no video of a run yet.'));
  return { stop() {} };
}

// A mode shape animated in box: the crane swinging about its equilibrium
// (the run's first sample) along the mode's shape vector, one cycle every
// 2 s; the largest coordinate of the shape moves by 0.05 m or 0.05 rad
// (about 3 degrees) times the exaggeration.
export function modeView(box, r, mode, k) {
  box.replaceChildren();
  if (!hasWebGL()) { box.append(el('p', { class: 'muted' }, 'No WebGL in this browser: the service\'s picture of the mode below.')); return { stop() {} }; }
  const st = stage(box, `Mode ${k} of ${r.label}, animated`);
  const crane = craneScene(r.spec);
  st.scene.add(crane.group);
  const q0 = coordsAt(r.spec, r.result, 0);
  const prism = new Set((r.spec.links || []).filter((l) => l.joint === 'prismatic').map((l) => l.name));
  st.view('iso');
  let live = true;
  const t0 = performance.now();
  const tick = (now) => {
    if (!live || !box.isConnected) return;
    const s = 0.05 * Math.sin((2 * Math.PI * (now - t0)) / 2000);
    const q = { ...q0 };
    for (const [c, a] of Object.entries(mode.shape || {})) {
      const lin = ['x', 'y', 'z'].includes(c) || prism.has(c);
      q[c] = (q[c] || 0) + s * a * (lin ? 1 : 180 / Math.PI);
    }
    const pts = crane.pose(q);
    box.dataset.phase = String(s);
    box.dataset.points = JSON.stringify(pts);
    st.render();
    requestAnimationFrame(tick);
  };
  requestAnimationFrame(tick);
  return { stop: () => { live = false; } };
}
