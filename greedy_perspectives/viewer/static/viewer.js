// The viewer page: draws api/scene.json (greedy_perspectives/viewer/scene.py documents it) with three.js.
// World frame: x right, y forward, z up (metres); yaw 0 looks along +y. Step t shows every actor and
// drone at its pose of step t. window.viewerState is a read-only snapshot for tests.
import * as THREE from 'three';
import { OrbitControls } from './vendor/three/OrbitControls.js';

const RUN_COLORS = ['#222222', '#d62728', '#1f77b4', '#2ca02c', '#9467bd', '#8c564b'];
const DRONE_SHAPES = [
  (r) => new THREE.SphereGeometry(r, 16, 12), (r) => new THREE.BoxGeometry(1.5 * r, 1.5 * r, 1.5 * r),
  (r) => new THREE.OctahedronGeometry(1.2 * r), (r) => new THREE.TetrahedronGeometry(1.4 * r),
];
const UNSEEN = new THREE.Color('#a0a0a0');
// viridis, 9 stops (matplotlib's), for coverage
const VIRIDIS = ['#440154', '#472d7b', '#3b528b', '#2c728e', '#21918c', '#28ae80', '#5ec962', '#addc30', '#fde725']
  .map((c) => new THREE.Color(c));

const S = { t: 0, playing: false, speed: 1, mode: 'actor', coverageRun: 0, sideBySide: false, selected: null,
  image: { loaded: false, t: null, run: null, robot: null }, ready: false, errors: [] };
let data, renderer, scene3, camera, controls, mapMesh, actors = [], runs = [];
const $ = (id) => document.getElementById(id);

function fail(msg) {
  S.errors.push(String(msg));
  const b = $('banner'); b.hidden = false; b.textContent = S.errors.join(' · ');
}
window.addEventListener('error', (e) => fail(e.message));
window.addEventListener('unhandledrejection', (e) => fail(e.reason && e.reason.message || e.reason));

function viridis(x) {
  const v = Math.min(1, Math.max(0, x)) * (VIRIDIS.length - 1), i = Math.min(VIRIDIS.length - 2, Math.floor(v));
  return VIRIDIS[i].clone().lerp(VIRIDIS[i + 1], v - i);
}

// ---- map -------------------------------------------------------------------------------------
function buildMap(w) {
  const g = w.grid_size, W = w.nx * g, H = w.ny * g;
  const ground = new THREE.Mesh(new THREE.PlaneGeometry(W, H), new THREE.MeshLambertMaterial({ color: '#f1eee6' }));
  ground.position.set(W / 2, H / 2, 0);
  scene3.add(ground);
  const grid = new THREE.GridHelper(Math.max(W, H), Math.max(w.nx, w.ny), '#cfcac0', '#dedad2');
  grid.rotation.x = Math.PI / 2; grid.position.set(Math.max(W, H) / 2, Math.max(W, H) / 2, 0.002);
  scene3.add(grid);
  const n = w.cells.length;
  mapMesh = new THREE.InstancedMesh(new THREE.BoxGeometry(g, g, 1), new THREE.MeshLambertMaterial(), Math.max(1, n));
  mapMesh.count = n;
  const top = Math.max(w.max_height, w.flight_altitude), m = new THREE.Matrix4(), c = new THREE.Color();
  w.cells.forEach(([i, j, h], k) => {
    m.makeScale(1, 1, h).setPosition((i + 0.5) * g, (j + 0.5) * g, h / 2);
    mapMesh.setMatrixAt(k, m);
    const v = 0.86 - 0.62 * h / (top * 1.15);  // darker is taller, as the bird's-eye figures
    c.setRGB(v, v, h >= w.flight_altitude ? v * 0.93 : v, THREE.SRGBColorSpace);
    mapMesh.setColorAt(k, c);
  });
  mapMesh.name = 'map';
  scene3.add(mapMesh);
}

// ---- actors ----------------------------------------------------------------------------------
function buildActors() {
  data.actors.forEach((a) => {
    const tris = a.triangles, pos = new Float32Array(tris.length * 9), shade = [];
    tris.forEach((tri, k) => {
      tri.forEach((p, v) => pos.set(p, 9 * k + 3 * v));
      const e1 = new THREE.Vector3().fromArray(tri[1]).sub(new THREE.Vector3().fromArray(tri[0]));
      const e2 = new THREE.Vector3().fromArray(tri[2]).sub(new THREE.Vector3().fromArray(tri[0]));
      const nrm = e1.cross(e2).normalize();  // top faces at 1 keep the exact actor colour
      shade.push(nrm.z > 0.5 ? 1.0 : nrm.z < -0.5 ? 0.45 : 0.62 + 0.22 * Math.abs(nrm.x));
    });
    const geo = new THREE.BufferGeometry();
    geo.setAttribute('position', new THREE.BufferAttribute(pos, 3));
    geo.setAttribute('color', new THREE.BufferAttribute(new Float32Array(pos.length), 3));
    const mesh = new THREE.Mesh(geo, new THREE.MeshBasicMaterial({ vertexColors: true, side: THREE.FrontSide }));
    const edges = new THREE.LineSegments(new THREE.EdgesGeometry(geo, 20), new THREE.LineBasicMaterial({ color: '#111' }));
    const group = new THREE.Group();
    group.add(mesh, edges);
    group.name = 'actor:' + a.name;
    scene3.add(group);
    actors.push({ a, group, mesh, edges, shade, color: new THREE.Color(a.color) });
    const item = document.createElement('span'), sw = document.createElement('span');
    item.className = 'legend-item'; sw.className = 'swatch'; sw.style.background = a.color;
    item.append(sw, a.name);
    $('actor-legend').appendChild(item);
  });
}

function paintActors(runIndex) {
  const mode = S.mode, r = data.runs[runIndex], cov = mode === 'actor' || !r ? null : r[mode];
  const max = cov ? Math.max(1e-12, ...cov[cov.length - 1]) : 1;
  actors.forEach((A) => {
    const col = A.mesh.geometry.attributes.color, c = new THREE.Color();
    A.a.face_of_triangle.forEach((f, k) => {
      if (cov) {
        const v = cov[S.t][A.a.face_offset + f];
        c.copy(v > 0 ? viridis(v / max) : UNSEEN);
      } else {
        c.copy(A.color).multiplyScalar(A.shade[k]);
      }
      for (let v = 0; v < 3; v++) col.setXYZ(3 * k + v, c.r, c.g, c.b);
    });
    col.needsUpdate = true;
    A.edges.material.color.set(cov ? A.a.color : '#111111');
  });
  return max;
}

// ---- drones ----------------------------------------------------------------------------------
function buildRuns() {
  const w = data.world, L = Math.max(w.nx, w.ny) * w.grid_size, r = Math.max(0.25, 0.012 * L);
  data.runs.forEach((run, k) => {
    const group = new THREE.Group(); group.name = 'run:' + run.label;
    const drones = run.robots.map((rb, i) => {
      const color = new THREE.Color(rb.color);
      const body = new THREE.Mesh(DRONE_SHAPES[k % DRONE_SHAPES.length](r), new THREE.MeshLambertMaterial({ color }));
      const nose = new THREE.Mesh(new THREE.ConeGeometry(0.45 * r, 1.4 * r, 10), new THREE.MeshLambertMaterial({ color: '#222' }));
      nose.position.set(0, 1.3 * r, 0);  // the cone points along local +y: the heading
      const drone = new THREE.Group(); drone.add(body, nose);
      body.userData = nose.userData = { run: k, robot: i };
      const fr = new THREE.BufferGeometry();
      fr.setAttribute('position', new THREE.BufferAttribute(new Float32Array(16 * 3), 3));
      const frLines = new THREE.LineSegments(fr, new THREE.LineBasicMaterial({ color }));
      const fillGeo = new THREE.BufferGeometry();
      fillGeo.setAttribute('position', new THREE.BufferAttribute(new Float32Array(12 * 3), 3));
      const fill = new THREE.Mesh(fillGeo, new THREE.MeshBasicMaterial({ color, transparent: true, opacity: 0.13,
        side: THREE.DoubleSide, depthWrite: false }));
      const trailGeo = new THREE.BufferGeometry().setFromPoints(rb.poses.map((p) => new THREE.Vector3(p[0], p[1], p[2])));
      const trailMat = k === 0 ? new THREE.LineBasicMaterial({ color })
        : new THREE.LineDashedMaterial({ color, dashSize: 0.6, gapSize: 0.35 });
      const trail = new THREE.Line(trailGeo, trailMat);
      if (k > 0) trail.computeLineDistances();
      group.add(drone, frLines, fill, trail);
      return { rb, drone, body, frLines, fill, trail };
    });
    scene3.add(group);
    runs.push({ run, group, drones, visible: true });
  });
}

function placeRun(R) {
  const t = S.t;
  R.drones.forEach((D) => {
    const p = D.rb.poses[t], f = D.rb.frustum[t];
    D.drone.position.set(p[0], p[1], p[2]);
    D.drone.rotation.set(0, 0, p[3]);
    D.drone.scale.setScalar(S.selected && S.selected.run === runs.indexOf(R) && S.selected.robot === D.rb.index ? 1.6 : 1);
    const a = D.frLines.geometry.attributes.position, apex = [p[0], p[1], p[2]];
    const seg = [];
    for (let c = 0; c < 4; c++) seg.push(apex, f[c], f[c], f[(c + 1) % 4]);
    seg.forEach((q, n) => a.setXYZ(n, q[0], q[1], q[2]));
    a.needsUpdate = true; D.frLines.geometry.computeBoundingSphere();
    const b = D.fill.geometry.attributes.position, tri = [];
    for (let c = 0; c < 4; c++) tri.push(apex, f[c], f[(c + 1) % 4]);
    tri.forEach((q, n) => b.setXYZ(n, q[0], q[1], q[2]));
    b.needsUpdate = true; D.fill.geometry.computeBoundingSphere();
    D.trail.geometry.setDrawRange(0, t + 1);
  });
}

// ---- time ------------------------------------------------------------------------------------
function setStep(t) {
  const T = data.world.horizon;
  S.t = Math.max(0, Math.min(T - 1, Math.round(t)));
  $('slider').value = S.t;
  $('step').textContent = `t = ${S.t} / ${T - 1} · ${(S.t * data.world.time_step).toFixed(1)} s`;
  actors.forEach((A) => {
    const [x, y, th] = A.a.trajectory[S.t];
    A.group.position.set(x, y, 0);
    A.group.rotation.set(0, 0, th);
  });
  runs.forEach(placeRun);
  updateColorbar(paintActors(S.coverageRun));
  drawPlot();
  showDrone();
}

let last = null, acc = 0;
function tick(now) {
  if (S.playing) {
    if (last !== null) acc += (now - last) / 1000 * S.speed / data.world.time_step;
    while (acc >= 1) {
      acc -= 1;
      if (S.t >= data.world.horizon - 1) { S.playing = false; $('play').textContent = '▶'; break; }
      setStep(S.t + 1);
    }
  }
  last = now;
  render();
  requestAnimationFrame(tick);
}

function togglePlay() {
  if (!S.playing && S.t >= data.world.horizon - 1) setStep(0);
  S.playing = !S.playing; acc = 0; last = null;
  $('play').textContent = S.playing ? '❚❚' : '▶';
}

// ---- panels ----------------------------------------------------------------------------------
function updateColorbar(max) {
  const box = $('colorbar-box');
  box.hidden = S.mode === 'actor' || !data.runs.length;  // no runs (serve's /viewer): no coverage
  if (box.hidden) return;
  const cv = $('colorbar'), ctx = cv.getContext('2d');
  for (let x = 0; x < cv.width; x++) { ctx.fillStyle = '#' + viridis(x / (cv.width - 1)).getHexString(THREE.SRGBColorSpace); ctx.fillRect(x, 0, 1, cv.height); }
  const fmt = (v) => v >= 1000 ? v.toExponential(2) : v.toPrecision(3);
  $('cb-mid').textContent = fmt(max / 2); $('cb-max').textContent = fmt(max);
  $('cb-units').textContent = `${data.units[S.mode]} of ${data.runs[S.coverageRun].label}, up to step ${S.t}; scale: its last step`;
  S.colorbar = { min: 0, max, units: data.units[S.mode] };
}

function drawPlot() {
  const cv = $('plot'), ctx = cv.getContext('2d'), W = cv.width, H = cv.height, T = data.world.horizon;
  const pad = { l: 44, r: 6, t: 6, b: 22 };
  ctx.clearRect(0, 0, W, H);
  const series = runs.filter((R) => R.visible).map((R) => ({ v: R.run.view_reward, c: RUN_COLORS[runs.indexOf(R) % RUN_COLORS.length], dash: [] }));
  if (S.selected) {
    const rb = data.runs[S.selected.run].robots[S.selected.robot];
    series.push({ v: rb.reward, c: rb.color, dash: [3, 3] });
  }
  const max = Math.max(1e-9, ...series.flatMap((s) => s.v));
  const X = (t) => pad.l + (W - pad.l - pad.r) * (T > 1 ? t / (T - 1) : 0), Y = (v) => H - pad.b - (H - pad.t - pad.b) * v / max;
  ctx.strokeStyle = '#999'; ctx.lineWidth = 1; ctx.setLineDash([]);
  ctx.strokeRect(pad.l, pad.t, W - pad.l - pad.r, H - pad.t - pad.b);
  ctx.fillStyle = '#555'; ctx.font = '10px sans-serif';
  ctx.fillText(max.toFixed(0), 2, pad.t + 8); ctx.fillText('0', pad.l - 10, H - pad.b);
  ctx.fillText('t', W / 2, H - 6); ctx.fillText(String(T - 1), W - pad.r - 12, H - 10); ctx.fillText('0', pad.l, H - 10);
  series.forEach((s) => {
    ctx.strokeStyle = s.c; ctx.lineWidth = 1.6; ctx.setLineDash(s.dash); ctx.beginPath();
    s.v.forEach((v, t) => (t ? ctx.lineTo(X(t), Y(v)) : ctx.moveTo(X(t), Y(v)))); ctx.stroke();
  });
  ctx.setLineDash([]); ctx.strokeStyle = '#e08000'; ctx.beginPath(); ctx.moveTo(X(S.t), pad.t); ctx.lineTo(X(S.t), H - pad.b); ctx.stroke();
}

function showDrone() {
  const box = $('drone');
  if (!S.selected) { box.hidden = true; return; }
  const { run, robot } = S.selected, R = data.runs[run], rb = R.robots[robot], t = S.t;
  box.hidden = false;
  $('drone-title').textContent = `${rb.name} of ${R.label}, t = ${t}`;
  const img = $('drone-img'), src = `api/image.png?run=${run}&robot=${robot}&t=${t}`;
  img.style.borderColor = rb.color;
  if (img.dataset.src !== src) {
    S.image = { loaded: false, t, run, robot };
    img.dataset.src = src;
    img.onload = () => { if (img.dataset.src === src) S.image = { loaded: true, t, run, robot, width: img.naturalWidth, height: img.naturalHeight }; };
    img.onerror = () => fail(`cannot load the view of ${rb.name} at t = ${t}`);
    img.src = src;
  }
  const p = rb.poses[t];
  $('drone-info').innerHTML = `its view reward at t: <b>${rb.reward[t].toFixed(1)}</b> ${data.units.reward}<br>` +
    `team R<sub>v</sub>(${t}) = ${R.view_reward[t].toFixed(1)}<br>pose x ${p[0].toFixed(2)}, y ${p[1].toFixed(2)}, ` +
    `z ${p[2].toFixed(2)} m, yaw ${p[3].toFixed(3)} rad; tilt ${rb.camera.tilt} rad`;
}

function buildRunTable() {
  const body = $('runs').tBodies[0];
  runs.forEach((R, k) => {
    const tr = document.createElement('tr'), mean = R.run.view_reward.reduce((a, b) => a + b, 0) / R.run.view_reward.length;
    tr.innerHTML = `<td><input type="checkbox" checked data-run="${k}" class="run-visible"></td>` +
      `<td><input type="radio" name="cov" value="${k}" ${k === 0 ? 'checked' : ''} class="run-coverage"></td>` +
      `<td><span class="swatch" style="background:${RUN_COLORS[k % RUN_COLORS.length]}"></span>${R.run.label}</td>` +
      `<td class="num">${mean.toFixed(1)}</td>`;
    body.appendChild(tr);
  });
  body.addEventListener('change', (e) => {
    const el = e.target, k = +(el.dataset.run ?? el.value);
    if (el.classList.contains('run-visible')) { runs[k].visible = el.checked; runs[k].group.visible = el.checked; }
    if (el.classList.contains('run-coverage')) S.coverageRun = k;
    setStep(S.t);
  });
}

// ---- rendering, picking ----------------------------------------------------------------------
// The viewports, left to right, in CSS pixels from the canvas's top-left corner: side by side with two
// or more runs shown, one per shown run (in the table's order) holding that run only; else the whole
// canvas holding every shown run. render, pick and the drones' screen positions all use this layout.
function viewports() {
  const cv = renderer.domElement, w = cv.clientWidth, h = cv.clientHeight, shown = runs.filter((R) => R.visible);
  if (!S.sideBySide || shown.length < 2) return [{ runs: shown, x: 0, w, h }];
  const vw = w / shown.length;
  return shown.map((R, i) => ({ runs: [R], x: i * vw, w: vw, h }));
}

function aim(vp) { camera.aspect = vp.w / vp.h; camera.updateProjectionMatrix(); }

function render() {
  const cv = renderer.domElement, w = cv.clientWidth, h = cv.clientHeight;
  if (cv.width !== Math.floor(w * devicePixelRatio) || cv.height !== Math.floor(h * devicePixelRatio)) renderer.setSize(w, h, false);
  const vps = viewports(), split = vps.length > 1;
  placeLabels(split ? vps : []);
  renderer.setScissorTest(split);
  vps.forEach((vp) => {
    if (split) {
      runs.forEach((Q) => { Q.group.visible = Q === vp.runs[0]; });
      if (S.mode !== 'actor') paintActors(runs.indexOf(vp.runs[0]));
    }
    aim(vp); renderer.setViewport(vp.x, 0, vp.w, h); renderer.setScissor(vp.x, 0, vp.w, h);
    renderer.render(scene3, camera);
  });
  if (!split) return;
  runs.forEach((Q) => { Q.group.visible = Q.visible; });
  if (S.mode !== 'actor') paintActors(S.coverageRun);
}

// Side by side, each viewport's label: the run, its planner and its team reward (at t and summed).
function labelText(R) {
  const v = R.run.view_reward, total = v.reduce((a, b) => a + b, 0);
  return `${R.run.label} · ${R.run.planner} · R_v(${S.t}) = ${v[S.t].toFixed(1)} · Σ_t R_v = ${total.toFixed(1)}`;
}

function placeLabels(vps) {
  const box = $('vp-labels');
  const want = vps.map((vp) => `${runs.indexOf(vp.runs[0])}|${labelText(vp.runs[0])}|${vp.x}|${vp.w}`).join('\n');
  if (box.dataset.key === want) return;  // render() runs every frame: touch the DOM only on a change
  box.dataset.key = want;
  box.replaceChildren(...vps.map((vp) => {
    const R = vp.runs[0], k = runs.indexOf(R), div = document.createElement('div'), span = document.createElement('span');
    div.className = 'vp-label'; div.dataset.run = k;
    div.style.left = `${vp.x}px`; div.style.width = `${vp.w}px`;
    span.style.setProperty('--run-color', RUN_COLORS[k % RUN_COLORS.length]);
    span.textContent = labelText(R);
    div.appendChild(span);
    return div;
  }));
}

// A click picks among the drones of the viewport under the pointer, with that viewport's projection.
function pick(ev) {
  const rect = renderer.domElement.getBoundingClientRect(), px = ev.clientX - rect.left, py = ev.clientY - rect.top;
  const vp = viewports().find((v) => px >= v.x && px < v.x + v.w);
  let hit = null;
  if (vp) {
    aim(vp);
    const ndc = new THREE.Vector2((px - vp.x) / vp.w * 2 - 1, -(py / vp.h) * 2 + 1);
    const ray = new THREE.Raycaster(); ray.setFromCamera(ndc, camera);
    hit = ray.intersectObjects(vp.runs.flatMap((R) => R.drones.flatMap((D) => D.drone.children)), false)[0];
  }
  S.selected = hit ? { run: hit.object.userData.run, robot: hit.object.userData.robot } : null;
  setStep(S.t);
}

// Where a drone of run R is drawn, in client pixels; null where R is hidden.
function screenOf(obj, R) {
  const rect = renderer.domElement.getBoundingClientRect(), v = new THREE.Vector3();
  const vp = viewports().find((q) => q.runs.includes(R));
  if (!vp) return null;
  aim(vp);
  obj.getWorldPosition(v).project(camera);
  return [rect.left + vp.x + (v.x + 1) / 2 * vp.w, rect.top + (1 - v.y) / 2 * vp.h];
}

function snapshot() {
  if (!S.ready) return { ready: false, errors: [...S.errors] };
  const xyz = (o) => [o.position.x, o.position.y, o.position.z];
  return {
    ready: true, t: S.t, horizon: data.world.horizon, playing: S.playing, speed: S.speed, mode: S.mode,
    coverageRun: S.coverageRun, sideBySide: S.sideBySide, errors: [...S.errors],
    counts: { mapBoxes: mapMesh.count, actors: actors.length, drones: runs.reduce((n, R) => n + R.drones.length, 0), runs: runs.length },
    actors: actors.map((A) => ({ name: A.a.name, position: xyz(A.group), yaw: A.group.rotation.z, color: A.a.color })),
    runs: runs.map((R) => ({ label: R.run.label, visible: R.visible, drones: R.drones.map((D) => ({
      name: D.rb.name, position: xyz(D.drone), yaw: D.drone.rotation.z, screen: screenOf(D.drone, R) })) })),
    labels: [...document.querySelectorAll('#vp-labels .vp-label')].map((el) => {
      const r = el.getBoundingClientRect();
      return { run: +el.dataset.run, text: el.textContent, left: r.left, width: r.width };
    }),
    camera: { view: camera.matrixWorldInverse.toArray(), projection: camera.projectionMatrix.toArray() },
    selected: S.selected ? { ...S.selected } : null, image: { ...S.image }, colorbar: S.colorbar ? { ...S.colorbar } : null,
  };
}
Object.defineProperty(window, 'viewerState', { get: () => Object.freeze(snapshot()), configurable: false });

// ---- start -----------------------------------------------------------------------------------
async function main() {
  const res = await fetch('api/scene.json');
  if (!res.ok) throw new Error(`api/scene.json: HTTP ${res.status}`);
  data = await res.json();
  data.runs.forEach((r) => r.robots.forEach((rb, i) => { rb.index = i; }));
  $('title').textContent = `${data.scenario}: ${data.runs.length} run${data.runs.length > 1 ? 's' : ''}`;
  document.title = `${data.scenario} · greedy-perspectives viewer`;
  renderer = new THREE.WebGLRenderer({ canvas: $('scene3d'), antialias: true, preserveDrawingBuffer: true });
  renderer.setPixelRatio(devicePixelRatio);
  scene3 = new THREE.Scene(); scene3.background = new THREE.Color('#e6edf3');
  scene3.add(new THREE.AmbientLight('#ffffff', 1.6));
  const sun = new THREE.DirectionalLight('#ffffff', 1.8); sun.position.set(0.4, -0.6, 1); scene3.add(sun);
  const w = data.world, W = w.nx * w.grid_size, H = w.ny * w.grid_size, D = Math.max(W, H);
  camera = new THREE.PerspectiveCamera(45, 1, 0.05, 20 * D); camera.up.set(0, 0, 1);
  camera.position.set(W / 2, -0.45 * H, 0.95 * D);
  controls = new OrbitControls(camera, renderer.domElement);
  controls.target.set(W / 2, H / 2, 0); controls.update();
  buildMap(w); buildActors(); buildRuns(); buildRunTable();
  const slider = $('slider'); slider.max = w.horizon - 1;
  slider.addEventListener('input', () => setStep(+slider.value));
  $('play').addEventListener('click', togglePlay);
  $('speed').addEventListener('change', (e) => { S.speed = +e.target.value; });
  $('mode').addEventListener('change', (e) => { S.mode = e.target.value; setStep(S.t); });
  $('side-by-side').addEventListener('change', (e) => { S.sideBySide = e.target.checked; });
  window.addEventListener('keydown', (e) => { if (e.code === 'Space' && e.target.tagName !== 'INPUT') { e.preventDefault(); togglePlay(); } });
  let down = null;
  renderer.domElement.addEventListener('pointerdown', (e) => { down = [e.clientX, e.clientY]; });
  renderer.domElement.addEventListener('pointerup', (e) => {
    if (down && Math.hypot(e.clientX - down[0], e.clientY - down[1]) < 5) pick(e);
    down = null;
  });
  setStep(0);
  S.ready = true;
  requestAnimationFrame(tick);
}
main().catch((e) => fail(e.message || e));
