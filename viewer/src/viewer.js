// knuckle's replay viewer: a run of `knuckle simulate` in 3-D, from the data the page
// inlines (<script type="application/json" id="replay-data">, written by
// core/src/replay/). The crane's pose at every instant comes from the joint angles through
// the spec's own frame chain (each frame: its parent's transform, then the translation by
// its offset, then the rotation about its axis by its coordinate), the same forward
// kinematics the generator derives; nothing of the crane's shape is hard-coded here.
//
// What the page rendered is written into <output id="replay-state"> synchronously on load
// and at every frame (data-t, data-tip-rendered, data-links-rendered, data-load-rendered,
// data-load-px, data-wire-rendered, data-wire-slack-rendered, data-webgl, data-ready), for
// the tests and for anyone checking a replay.
//
// The world frame is the CSV's: z up, origin on the slew axis in the slewing ring's plane,
// the arm along +y at theta1 = 0 (docs/conventions.md).

import * as THREE from 'three';
import { OrbitControls } from 'three/examples/jsm/controls/OrbitControls.js';

const data = JSON.parse(document.getElementById('replay-data').textContent);
const geometry = data.geometry;
// A study's page steps through its points: "time" is the point's index, each point
// with the geometry of its curve (`geometries`, `geometry_of`).
const points = data.mode === 'points';
const geometries = data.geometries || [geometry];
const times = points ? data.q[0].map((_, i) => i) : data.t;
const count = times.length;
const geometryAt = (i) => geometries[points ? data.geometry_of[i] : 0];
const state = document.getElementById('replay-state');

// ---- Forward kinematics through the spec's frames ----------------------------------

const AXES = { x: new THREE.Vector3(1, 0, 0), y: new THREE.Vector3(0, 1, 0), z: new THREE.Vector3(0, 0, 1) };

/** The joint angles at sample `i` [rad]. */
function anglesAt(i) {
  return data.q.map((column) => column[i]);
}

/** The joint angles at time `t` [s], linear between samples, exact at them (a study's
 *  point: the nearest). */
function anglesAtTime(t) {
  if (points) return anglesAt(Math.round(t));
  const [i, w] = bracket(t);
  if (w === 0) return anglesAt(i);
  return data.q.map((column) => column[i] * (1 - w) + column[i + 1] * w);
}

/** The sample at or before `t` and the weight of the next one. */
function bracket(t) {
  if (t <= times[0]) return [0, 0];
  if (t >= times[count - 1]) return [count - 1, 0];
  let lo = 0;
  let hi = count - 1;
  while (hi - lo > 1) {
    const mid = (lo + hi) >> 1;
    if (times[mid] <= t) lo = mid;
    else hi = mid;
  }
  const w = (t - times[lo]) / (times[hi] - times[lo]);
  return w === 0 ? [lo, 0] : [lo, w];
}

/** Each frame's world transform at angles `q` in geometry `g`. */
function frameTransforms(q, g = geometry) {
  const world = { world: new THREE.Matrix4() };
  for (const f of g.frames) {
    const m = world[f.parent].clone();
    m.multiply(new THREE.Matrix4().makeTranslation(f.offset[0], f.offset[1], f.offset[2]));
    const angle = f.coordinate === null ? f.angle : q[f.coordinate];
    m.multiply(new THREE.Matrix4().makeRotationAxis(AXES[f.axis], angle));
    world[f.name] = m;
  }
  return world;
}

/** The world position of named point `name` of geometry `g` under `transforms`. */
function pointAt(transforms, name, g = geometry) {
  const p = g.points.find((x) => x.name === name);
  return new THREE.Vector3(p.at[0], p.at[1], p.at[2]).applyMatrix4(transforms[p.frame]);
}

// ---- The scene ------------------------------------------------------------------------

const renderer = new THREE.WebGLRenderer({ antialias: true, preserveDrawingBuffer: true });
renderer.setPixelRatio(1);
renderer.setSize(window.innerWidth, window.innerHeight);
renderer.setClearColor(0xf4f6f8);
document.body.prepend(renderer.domElement);

const scene = new THREE.Scene();
scene.add(new THREE.HemisphereLight(0xffffff, 0x8899aa, 1.6));
const sun = new THREE.DirectionalLight(0xffffff, 2.2);
sun.position.set(4, -6, 9);
scene.add(sun);

// Floor grid in the xy plane (z up) and the axes: x red, y green, z blue.
const reach = geometry.reach;
const grid = new THREE.GridHelper(Math.ceil(reach * 2.5), Math.ceil(reach * 2.5) * 2, 0x99a3ad, 0xd0d5da);
grid.rotation.x = Math.PI / 2;
scene.add(grid);
scene.add(new THREE.AxesHelper(Math.max(0.5, reach / 4)));

// The view: the box around the base and the tip's path (and the load), from the front
// right and above, far enough for the whole box.
const box = new THREE.Box3(new THREE.Vector3(0, 0, 0), new THREE.Vector3(0, 0, 0));
for (let i = 0; i < count; i += Math.max(1, Math.floor(count / 200))) {
  box.expandByPoint(pointAt(frameTransforms(anglesAt(i), geometryAt(i)), geometry.tip, geometryAt(i)));
  if (data.load) box.expandByPoint(new THREE.Vector3(data.load[0][i], data.load[1][i], data.load[2][i]));
}
const centre = box.getCenter(new THREE.Vector3());
const size = Math.max(box.getSize(new THREE.Vector3()).length(), 0.5);
const camera = new THREE.PerspectiveCamera(40, window.innerWidth / window.innerHeight, 0.01, 200);
camera.up.set(0, 0, 1);
// Aimed a little above the box's centre, so that the crane stands below the panel.
const aim = centre.clone().add(new THREE.Vector3(0, 0, size * 0.14));
camera.position.copy(aim).add(new THREE.Vector3(1.0, -1.25, 0.55).multiplyScalar(size * 1.25));
const controls = new OrbitControls(camera, renderer.domElement);
controls.target.copy(aim);
controls.update();

const steel = new THREE.MeshStandardMaterial({ color: 0xd9a400, metalness: 0.2, roughness: 0.55 });
const dark = new THREE.MeshStandardMaterial({ color: 0x37474f, metalness: 0.4, roughness: 0.4 });
const chrome = new THREE.MeshStandardMaterial({ color: 0xcfd8dc, metalness: 0.8, roughness: 0.2 });
const loadMaterial = new THREE.MeshStandardMaterial({ color: 0x1565c0, metalness: 0.1, roughness: 0.6 });

/** A cylinder of `radius` whose axis runs from `a` to `b` (world). */
function placeBetween(mesh, a, b) {
  const d = new THREE.Vector3().subVectors(b, a);
  const length = Math.max(d.length(), 1e-9);
  mesh.position.copy(a).addScaledVector(d, 0.5);
  mesh.quaternion.setFromUnitVectors(new THREE.Vector3(0, 1, 0), d.clone().divideScalar(length));
  mesh.scale.set(1, length, 1);
}

function cylinder(radius, material) {
  const mesh = new THREE.Mesh(new THREE.CylinderGeometry(radius, radius, 1, 20), material);
  scene.add(mesh);
  return mesh;
}

const member = reach / 110;
// A beam from each frame's origin to each child frame's origin, and to the tip.
const beams = [];
for (const f of geometry.frames) {
  const children = geometry.frames.filter((c) => c.parent === f.name).map((c) => ({ frame: c.name }));
  const tip = geometry.points.find((p) => p.name === geometry.tip && p.frame === f.name);
  const ends = tip ? children.concat([{ point: tip.name }]) : children;
  for (const end of ends) beams.push({ from: f.name, end, mesh: cylinder(f.parent === 'world' ? member * 1.6 : member, steel) });
}
// The actuators: housing from the base pin, rod to the top pin.
const actuators = geometry.links.map((l) => ({
  link: l,
  housing: cylinder(member * 0.75, dark),
  rod: cylinder(member * 0.4, chrome),
}));
const pins = geometry.points.map((p) => {
  const mesh = new THREE.Mesh(new THREE.SphereGeometry(member * 0.9, 16, 12), p.name === geometry.tip ? dark : chrome);
  scene.add(mesh);
  return { name: p.name, mesh };
});
const tipPin = pins.find((p) => p.name === geometry.tip).mesh;

// The load and the wire from the tip to it: with the run's wire table an element per
// pair of nodes (tip, node 1, ..., node N at the load), the slack ones orange and thin;
// else one straight line, orange while an element is slack.
let loadMesh = null;
let wire = null;
const wireMaterial = new THREE.MeshStandardMaterial({ color: 0x263238, metalness: 0.6, roughness: 0.4 });
const slackMaterial = new THREE.MeshStandardMaterial({ color: 0xe65100, metalness: 0.1, roughness: 0.7 });
const wireElements = [];
const wireNodes = [];
if (data.load) {
  const size = Math.max(0.05, reach / 25);
  loadMesh = new THREE.Mesh(new THREE.BoxGeometry(size, size, size), loadMaterial);
  scene.add(loadMesh);
  if (data.wire) {
    for (let j = 0; j < data.wire.nodes.length; j++) {
      wireElements.push(cylinder(member * 0.4, wireMaterial));
      const node = new THREE.Mesh(new THREE.SphereGeometry(member * 0.55, 10, 8), dark);
      scene.add(node);
      wireNodes.push(node);
    }
  } else {
    wire = new THREE.Line(new THREE.BufferGeometry(), new THREE.LineBasicMaterial({ color: 0x263238 }));
    wire.geometry.setAttribute('position', new THREE.Float32BufferAttribute(new Float32Array(6), 3));
    scene.add(wire);
  }
}

// The tip's path over the whole run.
{
  const path = new Float32Array(count * 3);
  for (let i = 0; i < count; i++) {
    const g = geometryAt(i);
    const p = pointAt(frameTransforms(anglesAt(i), g), geometry.tip, g);
    path.set([p.x, p.y, p.z], i * 3);
  }
  if (points) {
    // A study's tips as dots: blue within the strokes, orange outside, grey not evaluable.
    const colours = new Float32Array(count * 3);
    for (let i = 0; i < count; i++) {
      const w = data.within[i];
      colours.set(w === 1 ? [0.1, 0.4, 0.8] : w === 0 ? [0.9, 0.4, 0.05] : [0.6, 0.6, 0.6], i * 3);
    }
    const dots = new THREE.BufferGeometry();
    dots.setAttribute('position', new THREE.BufferAttribute(path, 3));
    dots.setAttribute('color', new THREE.BufferAttribute(colours, 3));
    scene.add(new THREE.Points(dots, new THREE.PointsMaterial({ size: 3, sizeAttenuation: false, vertexColors: true })));
  } else {
    const line = new THREE.Line(new THREE.BufferGeometry(), new THREE.LineBasicMaterial({ color: 0xc62828 }));
    line.geometry.setAttribute('position', new THREE.BufferAttribute(path, 3));
    scene.add(line);
  }
}

// ---- Posing and what was rendered ------------------------------------------------------

let current = { t: times[0], tip: null, links: [], load: null };

/** The column `values` at time `t`, linear between samples. */
function columnAt(values, t) {
  const [i, w] = bracket(t);
  return w === 0 ? values[i] : values[i] * (1 - w) + values[i + 1] * w;
}

function pose(t) {
  const g = geometryAt(points ? Math.round(t) : 0);
  const transforms = frameTransforms(anglesAtTime(t), g);
  const world = (name) => pointAt(transforms, name, g);
  for (const b of beams) {
    const a = new THREE.Vector3().setFromMatrixPosition(transforms[b.from]);
    const end = b.end.frame ? new THREE.Vector3().setFromMatrixPosition(transforms[b.end.frame]) : world(b.end.point);
    placeBetween(b.mesh, a, end);
  }
  for (const p of pins) p.mesh.position.copy(world(p.name));
  const links = [];
  for (const a of actuators) {
    const base = world(a.link.from);
    const top = world(a.link.to);
    const length = base.distanceTo(top);
    const along = new THREE.Vector3().subVectors(top, base).divideScalar(length);
    const housing = Math.min(a.link.stroke[0] * 0.9, length * 0.9);
    placeBetween(a.housing, base, base.clone().addScaledVector(along, housing));
    placeBetween(a.rod, top.clone().addScaledVector(along, -(length - housing * 0.15)), top);
    links.push(length);
  }
  let load = null;
  if (loadMesh) {
    load = new THREE.Vector3(columnAt(data.load[0], t), columnAt(data.load[1], t), columnAt(data.load[2], t));
    loadMesh.position.copy(load);
    const tip = world(geometry.tip);
    if (wire) {
      wire.geometry.attributes.position.array.set([tip.x, tip.y, tip.z, load.x, load.y, load.z]);
      wire.geometry.attributes.position.needsUpdate = true;
      const slack = data.slack && columnAt(data.slack, t) > 0.5;
      wire.material.color.set(slack ? 0xe65100 : 0x263238);
    }
    let above = tip;
    data.wire?.nodes.forEach((n, j) => {
      const node = new THREE.Vector3(columnAt(n[0], t), columnAt(n[1], t), columnAt(n[2], t));
      const slack = columnAt(data.wire.slack[j], t) > 0.5;
      wireNodes[j].position.copy(node);
      placeBetween(wireElements[j], above, node);
      wireElements[j].material = slack ? slackMaterial : wireMaterial;
      wireElements[j].scale.x = wireElements[j].scale.z = slack ? 0.5 : 1;
      above = node;
    });
  }
  scene.updateMatrixWorld(true);
  current = { t, tip: new THREE.Vector3().setFromMatrixPosition(tipPin.matrixWorld), links, load };
}

function fixed(v) {
  return Number(v.toFixed(9)).toString();
}

function writeState() {
  const s = state.dataset;
  s.t = fixed(current.t);
  s.tipRendered = [current.tip.x, current.tip.y, current.tip.z].map(fixed).join(',');
  s.linksRendered = current.links.map(fixed).join(',');
  if (current.load) {
    s.loadRendered = [current.load.x, current.load.y, current.load.z].map(fixed).join(',');
    const ndc = loadMesh.getWorldPosition(new THREE.Vector3()).project(camera);
    const w = renderer.domElement.clientWidth;
    const h = renderer.domElement.clientHeight;
    s.loadPx = [((ndc.x + 1) / 2) * w, ((1 - ndc.y) / 2) * h].map((v) => v.toFixed(1)).join(',');
  }
  if (wireNodes.length) {
    // Each node where its sphere was drawn, and each element as drawn: 1 slack, 0 taut.
    s.wireRendered = wireNodes
      .map((n) => new THREE.Vector3().setFromMatrixPosition(n.matrixWorld))
      .map((p) => [p.x, p.y, p.z].map(fixed).join(','))
      .join(';');
    s.wireSlackRendered = wireElements.map((e) => (e.material === slackMaterial ? 1 : 0)).join(',');
  }
  const gl = renderer.getContext();
  const info = gl.getExtension('WEBGL_debug_renderer_info');
  s.webgl = info ? gl.getParameter(info.UNMASKED_RENDERER_WEBGL) : gl.getParameter(gl.RENDERER);
  s.ready = '1';
}

// ---- The HUD, the plot and the controls ------------------------------------------------

const hud = document.getElementById('hud');
const slider = document.getElementById('time');
const playButton = document.getElementById('play');
const speedSelect = document.getElementById('speed');
const plot = document.getElementById('plot');
slider.max = String(times[count - 1]);
slider.min = String(times[0]);
slider.step = points ? '1' : 'any';

const degrees = (r) => (Math.abs(r) < 8.7e-5 ? 0 : (r * 180) / Math.PI).toFixed(2);

function showHud() {
  const q = anglesAtTime(current.t);
  const i = Math.round(current.t);
  const within = points ? ['outside the strokes', 'within the strokes'][data.within[i]] || 'not evaluable' : '';
  const lines = [points ? `point ${i} of ${count}: ${data.labels[data.geometry_of[i]]}, ${within}` : `t = ${current.t.toFixed(3)} s`];
  q.forEach((v, k) => lines.push(`${geometry.coordinates[k]} = ${degrees(v)} deg`));
  if (data.tension) lines.push(`tension = ${columnAt(data.tension, current.t).toFixed(1)} N`);
  if (data.wire) {
    const slack = data.wire.slack.filter((v) => columnAt(v, current.t) > 0.5).length;
    lines.push(`slack elements: ${slack} of ${data.wire.slack.length}`);
  }
  const stops = data.stops
    .filter((s) => columnAt(s.values, current.t) > 0.5)
    .map((s) => s.name)
    .join(', ');
  if (!points) lines.push(`stops: ${stops || 'none'}`);
  hud.textContent = lines.join('\n');
}

function drawPlot() {
  if (data.plot.length === 0) {
    plot.style.display = 'none';
    return;
  }
  const ctx = plot.getContext('2d');
  const w = plot.width;
  const h = plot.height;
  ctx.clearRect(0, 0, w, h);
  ctx.fillStyle = 'rgba(255,255,255,0.85)';
  ctx.fillRect(0, 0, w, h);
  const [t0, t1] = [times[0], times[count - 1]];
  const x = (t) => ((t - t0) / Math.max(t1 - t0, 1e-9)) * (w - 10) + 5;
  const colours = ['#1f77b4', '#d62728', '#2ca02c', '#9467bd'];
  data.plot.forEach((column, k) => {
    const finite = column.values.filter((v) => Number.isFinite(v));
    const lo = Math.min(...finite);
    const hi = Math.max(...finite);
    const y = (v) => h - 14 - ((v - lo) / Math.max(hi - lo, 1e-12)) * (h - 24);
    ctx.strokeStyle = colours[k % colours.length];
    ctx.beginPath();
    column.values.forEach((v, i) => (i === 0 ? ctx.moveTo(x(times[i]), y(v)) : ctx.lineTo(x(times[i]), y(v))));
    ctx.stroke();
    ctx.fillStyle = ctx.strokeStyle;
    ctx.font = '11px sans-serif';
    ctx.fillText(column.label, 6 + 150 * k, h - 2);
  });
  ctx.strokeStyle = '#000';
  ctx.beginPath();
  ctx.moveTo(x(current.t), 0);
  ctx.lineTo(x(current.t), h - 12);
  ctx.stroke();
}

function show(t) {
  pose(Math.min(Math.max(t, times[0]), times[count - 1]));
  renderer.render(scene, camera);
  writeState();
  showHud();
  drawPlot();
  slider.value = String(current.t);
}

let playing = false;
let lastFrame = null;

function frame(now) {
  if (!playing) return;
  if (lastFrame !== null) {
    // A study steps through 25 points a second at 1x.
    const rate = points ? 25 : 1;
    let t = current.t + ((now - lastFrame) / 1000) * rate * Number(speedSelect.value);
    if (t >= times[count - 1]) {
      t = times[count - 1];
      playing = false;
      playButton.textContent = 'play';
    }
    show(t);
  }
  lastFrame = now;
  requestAnimationFrame(frame);
}

playButton.addEventListener('click', () => {
  playing = !playing;
  playButton.textContent = playing ? 'pause' : 'play';
  if (playing) {
    if (current.t >= times[count - 1]) show(times[0]);
    lastFrame = null;
    requestAnimationFrame(frame);
  }
});
slider.addEventListener('input', () => {
  show(Number(slider.value));
  history.replaceState(null, '', `#t=${current.t.toFixed(3)}`);
});
controls.addEventListener('change', () => {
  renderer.render(scene, camera);
  writeState();
});
window.addEventListener('resize', () => {
  camera.aspect = window.innerWidth / window.innerHeight;
  camera.updateProjectionMatrix();
  renderer.setSize(window.innerWidth, window.innerHeight);
  show(current.t);
});

// `#t=2.5`: the instant to open at.
function hashTime() {
  const m = /(?:^#|&)t=([0-9.eE+-]+)/.exec(window.location.hash);
  return m ? Number(m[1]) : times[0];
}
window.addEventListener('hashchange', () => show(hashTime()));

// Synchronously on load: pose, render and write what was rendered.
show(hashTime());
