// p2a-server's browser viewer: lists the server's sessions and shows one live from the JSON
// endpoints of server/viewer/viewer_server.cc, which print the gRPC API's messages (protobuf
// JSON, the proto's field names): the views with the MLLM's points and the projected 3D answer,
// the point cloud coloured by relevancy with the ranked grasps (three.js), the stage timings and
// the agreement scores, and a form that adds a prompt (the AddPrompt call).
import * as THREE from 'three';
import {OrbitControls} from 'three/addons/controls/OrbitControls.js';

const token = new URLSearchParams(location.search).get('token');
// The server's token for this page's writes, without --tokens (another site's page cannot read it).
const writeToken = document.querySelector('meta[name="p2a-write-token"]')?.content || '';
const $ = (id) => document.getElementById(id);

// What the page has read of the selected session; window.p2aViewer for tests and the console.
const state = {
  sessionId: null,
  lastSeq: 0,
  summary: null,
  frames: new Map(),  // frame index -> Frame (X_WC, intrinsics)
  points: new Map(),  // "prompt/frame" -> [ImagePoint]
  result: null,
  resultJson: '',
  prompt: 0,  // the prompt shown
  cloud: null,  // {positions, colors, relevancy: [Float32Array per prompt], count}
  cloudFor: '',  // the result the cloud was fetched for
  cloudError: '',
  stats: {cloudPoints: 0, graspsDrawn: 0, chosenGrasp: -1, answerDrawn: false},
  polling: null,
};
window.p2aViewer = state;

function withToken(url) {
  return token ? `${url}${url.includes('?') ? '&' : '?'}token=${encodeURIComponent(token)}` : url;
}

// A JSON endpoint; errors carry the server's message ({"code", "status", "message"}).
async function api(path, options = {}) {
  const headers = Object.assign({}, options.headers || {});
  if (token) headers['Authorization'] = `Bearer ${token}`;
  if (writeToken && options.method && options.method !== 'GET') {
    headers['X-P2A-Write-Token'] = writeToken;
  }
  const response = await fetch(path, Object.assign({}, options, {headers}));
  if (!response.ok) {
    let message = `${response.status} ${response.statusText}`;
    try {
      const body = await response.json();
      message = `${body.status}: ${body.message}`;
    } catch (e) { /* not JSON */ }
    const error = new Error(message);
    error.httpStatus = response.status;
    throw error;
  }
  return options.binary ? response.arrayBuffer() : response.json();
}

const fmt = (v, digits = 3) => Number(v).toFixed(digits);
const vec = (p) => `(${fmt(p.x)}, ${fmt(p.y)}, ${fmt(p.z)})`;
const shortState = (s) => String(s).replace('SESSION_STATE_', '').toLowerCase();
const shortMode = (m) => String(m).replace('GROUNDING_MODE_', '').toLowerCase().replace('_', '-');
const finalStates = ['SESSION_STATE_DONE', 'SESSION_STATE_FAILED', 'SESSION_STATE_CANCELLED',
                     'SESSION_STATE_INTERRUPTED'];

// ---- geometry (types.proto's conventions: X_WC maps camera to world, OpenCV camera axes)

function quatToMatrix3(q) {
  const {w, x, y, z} = q;
  return [
    [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
    [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
    [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
  ];
}

function poseMatrix4(X) {
  const R = quatToMatrix3(X.rotation);
  const t = X.translation;
  return new THREE.Matrix4().set(
      R[0][0], R[0][1], R[0][2], t.x, R[1][0], R[1][1], R[1][2], t.y,
      R[2][0], R[2][1], R[2][2], t.z, 0, 0, 0, 1);
}

// p_W into the frame's image, normalised [0, 1] (types.proto's image points); null behind the
// camera or outside the image. Brown-Conrady distortion as OpenCV's.
function projectNormalised(frame, p) {
  const R = quatToMatrix3(frame.X_WC.rotation);
  const t = frame.X_WC.translation;
  const d = [p.x - t.x, p.y - t.y, p.z - t.z];
  // p_C = R^T (p_W - t)
  const c = [0, 1, 2].map((j) => R[0][j] * d[0] + R[1][j] * d[1] + R[2][j] * d[2]);
  if (c[2] <= 1e-6) return null;
  const k = frame.intrinsics;
  let x = c[0] / c[2], y = c[1] / c[2];
  const r2 = x * x + y * y;
  const radial = 1 + k.k1 * r2 + k.k2 * r2 * r2 + k.k3 * r2 * r2 * r2;
  const xd = x * radial + 2 * k.p1 * x * y + k.p2 * (r2 + 2 * x * x);
  const yd = y * radial + k.p1 * (r2 + 2 * y * y) + 2 * k.p2 * x * y;
  const u = k.fx * xd + k.cx, v = k.fy * yd + k.cy;
  const nx = (u + 0.5) / k.width, ny = (v + 0.5) / k.height;
  if (nx < 0 || nx > 1 || ny < 0 || ny > 1) return null;
  return {x: nx, y: ny};
}

// Google's Turbo colour map, polynomial approximation; t in [0, 1] to [r, g, b] in [0, 1].
function turbo(t) {
  t = Math.min(1, Math.max(0, t));
  const r = 0.13572138 + t * (4.61539260 + t * (-42.66032258 + t * (132.13108234 +
            t * (-152.94239396 + t * 59.28637943))));
  const g = 0.09140261 + t * (2.19418839 + t * (4.84296658 + t * (-14.18503333 +
            t * (4.27729857 + t * 2.82956604))));
  const b = 0.10667330 + t * (12.64194608 + t * (-60.58204836 + t * (110.36276771 +
            t * (-89.90310912 + t * 27.34824973))));
  return [r, g, b].map((v) => Math.min(1, Math.max(0, v)));
}

// ---- binary PLY (common/io/ply.cc: little-endian vertices, x y z, colour, relevancy_<i>)

const plyTypes = {
  char: ['getInt8', 1], uchar: ['getUint8', 1], int8: ['getInt8', 1], uint8: ['getUint8', 1],
  short: ['getInt16', 2], ushort: ['getUint16', 2], int16: ['getInt16', 2],
  uint16: ['getUint16', 2], int: ['getInt32', 4], uint: ['getUint32', 4],
  int32: ['getInt32', 4], uint32: ['getUint32', 4], float: ['getFloat32', 4],
  float32: ['getFloat32', 4], double: ['getFloat64', 8], float64: ['getFloat64', 8],
};

function parsePly(buffer) {
  const bytes = new Uint8Array(buffer);
  const marker = 'end_header\n';
  let end = -1;
  for (let i = 0; i + marker.length <= Math.min(bytes.length, 4096); ++i) {
    let match = true;
    for (let j = 0; j < marker.length && match; ++j) match = bytes[i + j] === marker.charCodeAt(j);
    if (match) { end = i + marker.length; break; }
  }
  if (end < 0) throw new Error('cloud: no PLY header');
  const header = new TextDecoder().decode(bytes.subarray(0, end)).split('\n');
  if (!header.includes('format binary_little_endian 1.0')) {
    throw new Error('cloud: not a binary little-endian PLY');
  }
  let count = 0, inVertex = false, stride = 0;
  const props = [];
  for (const line of header) {
    const f = line.trim().split(/\s+/);
    if (f[0] === 'element') { inVertex = f[1] === 'vertex'; if (inVertex) count = Number(f[2]); }
    if (f[0] === 'property' && inVertex) {
      const type = plyTypes[f[1]];
      if (!type) throw new Error(`cloud: PLY property type ${f[1]}`);
      props.push({name: f[2], get: type[0], offset: stride});
      stride += type[1];
    }
  }
  const view = new DataView(buffer, end);
  if (view.byteLength < count * stride) throw new Error('cloud: PLY shorter than its header says');
  const column = (name) => props.find((p) => p.name === name);
  const read = (prop, i) => view[prop.get](i * stride + prop.offset, true);
  const positions = new Float32Array(count * 3);
  const grey = new Float32Array(count);
  const [px, py, pz] = ['x', 'y', 'z'].map(column);
  const [cr, cg, cb] = ['red', 'green', 'blue'].map(column);
  const relevancy = [];
  for (let p = 0; column(`relevancy_${p}`); ++p) relevancy.push(new Float32Array(count));
  for (let i = 0; i < count; ++i) {
    positions[3 * i] = read(px, i);
    positions[3 * i + 1] = read(py, i);
    positions[3 * i + 2] = read(pz, i);
    grey[i] = cr ? (0.299 * read(cr, i) + 0.587 * read(cg, i) + 0.114 * read(cb, i)) / 255 : 0.5;
    for (let p = 0; p < relevancy.length; ++p) relevancy[p][i] = read(column(`relevancy_${p}`), i);
  }
  return {count, positions, grey, relevancy};
}

// ---- the 3D view

const scene3d = (() => {
  const canvas = $('scene');
  // preserveDrawingBuffer: the test reads the canvas back (a pixel check, a screenshot).
  const renderer = new THREE.WebGLRenderer({canvas, antialias: true, preserveDrawingBuffer: true});
  renderer.setPixelRatio(1);
  const scene = new THREE.Scene();
  scene.background = new THREE.Color(0x1e2228);
  const camera = new THREE.PerspectiveCamera(45, canvas.width / canvas.height, 0.005, 20);
  camera.up.set(0, 0, 1);  // W is z up
  camera.position.set(0.9, 0.0, 0.6);
  const controls = new OrbitControls(camera, canvas);
  controls.target.set(0.45, 0, 0);
  controls.update();
  const groups = {cloud: new THREE.Group(), grasps: new THREE.Group(), answer: new THREE.Group(),
                  cameras: new THREE.Group()};
  Object.values(groups).forEach((g) => scene.add(g));
  scene.add(new THREE.AmbientLight(0xffffff, 1.0));
  let framed = '';
  const render = () => renderer.render(scene, camera);
  controls.addEventListener('change', render);
  const resize = () => {
    const w = canvas.clientWidth || canvas.width, h = canvas.clientHeight || canvas.height;
    renderer.setSize(w, h, false);
    camera.aspect = w / h;
    camera.updateProjectionMatrix();
    render();
  };
  new ResizeObserver(resize).observe(canvas);

  function clear(group) {
    for (const child of [...group.children]) {
      group.remove(child);
      child.traverse((o) => { o.geometry?.dispose(); o.material?.dispose(); });
    }
  }

  // Looks at the cloud from where the scan's cameras were, once per session.
  function frame(sessionId, center, frames) {
    if (framed === sessionId) return;
    framed = sessionId;
    controls.target.copy(center);
    let eye = new THREE.Vector3(center.x - 0.45, center.y, center.z + 0.45);
    if (frames.length > 0) {
      eye = new THREE.Vector3();
      for (const f of frames) eye.add(new THREE.Vector3(f.X_WC.translation.x,
                                                         f.X_WC.translation.y,
                                                         f.X_WC.translation.z));
      eye.divideScalar(frames.length);
      eye.sub(center).multiplyScalar(1.1).add(center);
    }
    camera.position.copy(eye);
    controls.update();
  }

  function setCloud(cloud, prompt) {
    clear(groups.cloud);
    if (!cloud) return;
    const colors = new Float32Array(cloud.count * 3);
    const r = cloud.relevancy[prompt];
    let lo = Infinity, hi = -Infinity;
    if (r) for (let i = 0; i < cloud.count; ++i) { lo = Math.min(lo, r[i]); hi = Math.max(hi, r[i]); }
    const span = Math.max(hi - lo, 1e-6);
    for (let i = 0; i < cloud.count; ++i) {
      // As p2a ground's cloud.ply: turbo over the prompt's range, blended into the scene's grey
      // where the relevancy is low.
      const a = r ? (r[i] - lo) / span : 0;
      const c = turbo(a);
      for (let k = 0; k < 3; ++k) colors[3 * i + k] = a * c[k] + (1 - a) * cloud.grey[i];
    }
    const geometry = new THREE.BufferGeometry();
    geometry.setAttribute('position', new THREE.BufferAttribute(cloud.positions, 3));
    geometry.setAttribute('color', new THREE.BufferAttribute(colors, 3));
    const points = new THREE.Points(geometry, new THREE.PointsMaterial(
        {size: 2, sizeAttenuation: false, vertexColors: true}));
    groups.cloud.add(points);
    geometry.computeBoundingBox();
  }

  // A parallel-jaw gripper in G (types.proto: x approach, y closing, origin at the contact
  // centre), the Franka hand's fingers (0.054 m): fingertips depth_m past the contact centre.
  function gripperSegments(grasp) {
    const w = grasp.width_m / 2, tip = grasp.depth_m, base = grasp.depth_m - 0.054;
    const back = base - 0.04;
    return [[base, -w, 0], [tip, -w, 0], [base, w, 0], [tip, w, 0], [base, -w, 0], [base, w, 0],
            [back, 0, 0], [base, 0, 0]];
  }

  function setGrasps(grasps, order) {
    clear(groups.grasps);
    order.forEach((index, rank) => {
      const grasp = grasps[index];
      const X = poseMatrix4(grasp.X_WG);
      const segments = gripperSegments(grasp);
      if (rank === 0) {
        // The chosen grasp: solid bars, bright green, drawn over the cloud.
        const material = new THREE.MeshBasicMaterial({color: 0x30ff60, depthTest: false});
        for (let s = 0; s < segments.length; s += 2) {
          const a = new THREE.Vector3(...segments[s]).applyMatrix4(X);
          const b = new THREE.Vector3(...segments[s + 1]).applyMatrix4(X);
          const bar = new THREE.Mesh(new THREE.CylinderGeometry(0.003, 0.003, a.distanceTo(b), 8),
                                     material);
          bar.position.copy(a).add(b).multiplyScalar(0.5);
          bar.quaternion.setFromUnitVectors(new THREE.Vector3(0, 1, 0),
                                            b.clone().sub(a).normalize());
          bar.renderOrder = 2;
          bar.userData = {rank, grasp: index};
          groups.grasps.add(bar);
        }
      } else {
        const geometry = new THREE.BufferGeometry().setFromPoints(
            segments.map((p) => new THREE.Vector3(...p).applyMatrix4(X)));
        const lines = new THREE.LineSegments(geometry, new THREE.LineBasicMaterial(
            {color: 0x7fb2ff, transparent: true, opacity: 0.7}));
        lines.userData = {rank, grasp: index};
        groups.grasps.add(lines);
      }
    });
  }

  function setAnswer(modes) {
    clear(groups.answer);
    modes.forEach((mode, m) => {
      const sphere = new THREE.Mesh(new THREE.SphereGeometry(m === 0 ? 0.006 : 0.004, 16, 12),
                                    new THREE.MeshBasicMaterial(
                                        {color: m === 0 ? 0xff3cff : 0xffa040, depthTest: false}));
      sphere.position.set(mode.p_W.x, mode.p_W.y, mode.p_W.z);
      sphere.renderOrder = 3;
      groups.answer.add(sphere);
    });
  }

  // Each view's camera as a small pyramid.
  function setCameras(frames) {
    clear(groups.cameras);
    const s = 0.03;
    const corners = [[-s, -s * 0.6, s], [s, -s * 0.6, s], [s, s * 0.6, s], [-s, s * 0.6, s]];
    const pts = [];
    for (const f of frames) {
      const X = poseMatrix4(f.X_WC);
      const o = new THREE.Vector3(0, 0, 0).applyMatrix4(X);
      const c = corners.map((p) => new THREE.Vector3(...p).applyMatrix4(X));
      for (let i = 0; i < 4; ++i) pts.push(o, c[i], c[i], c[(i + 1) % 4]);
    }
    if (pts.length === 0) return;
    groups.cameras.add(new THREE.LineSegments(new THREE.BufferGeometry().setFromPoints(pts),
                                              new THREE.LineBasicMaterial({color: 0x8890a0})));
  }

  return {render, frame, setCloud, setGrasps, setAnswer, setCameras, groups, renderer};
})();
state.scene = scene3d;

// ---- the views

function viewFigure(index) {
  let figure = document.querySelector(`.view[data-frame="${index}"]`);
  if (figure) return figure;
  figure = document.createElement('figure');
  figure.className = 'view';
  figure.dataset.frame = index;
  figure.dataset.points = '0';
  figure.dataset.answer = 'none';
  const img = document.createElement('img');
  img.alt = `frame ${index}`;
  const overlay = document.createElement('canvas');
  const caption = document.createElement('figcaption');
  caption.textContent = `frame ${index}`;
  figure.append(img, overlay, caption);
  img.addEventListener('load', () => {
    overlay.width = img.naturalWidth;
    overlay.height = img.naturalHeight;
    drawView(index);
  });
  img.src = withToken(`/api/sessions/${state.sessionId}/frames/${index}.jpg`);
  // In frame order, whatever order they arrive in.
  const views = $('views');
  const next = [...views.children].find((c) => Number(c.dataset.frame) > index);
  views.insertBefore(figure, next || null);
  return figure;
}

function drawView(index) {
  const figure = document.querySelector(`.view[data-frame="${index}"]`);
  const frame = state.frames.get(index);
  if (!figure || !frame) return;
  const overlay = figure.querySelector('canvas');
  const g = overlay.getContext('2d');
  const W = overlay.width, H = overlay.height;
  g.clearRect(0, 0, W, H);
  const points = state.points.get(`${state.prompt}/${index}`);
  let caption = `frame ${index}: `;
  if (points === undefined) {
    caption += 'waiting for the MLLM';
  } else {
    caption += points.length === 0 ? 'not in the image, says the MLLM' :
                                     `${points.length} point${points.length > 1 ? 's' : ''}`;
  }
  const unit = W / 320;  // sizes at a 320 px thumbnail
  for (const p of points || []) {
    g.beginPath();
    g.arc(p.x * W, p.y * H, 4 * unit, 0, 2 * Math.PI);
    g.fillStyle = '#ffe000';
    g.fill();
    g.lineWidth = 1.5 * unit;
    g.strokeStyle = '#000';
    g.stroke();
  }
  figure.dataset.points = String((points || []).length);
  const prompt = state.result?.prompts?.[state.prompt];
  figure.dataset.answer = 'none';
  if (prompt && prompt.modes.length > 0) {
    const q = projectNormalised(frame, prompt.modes[0].p_W);
    if (q) {
      // As the contact sheet of p2a ground: a magenta ring and cross.
      const x = q.x * W, y = q.y * H;
      g.strokeStyle = '#ff3cff';
      g.lineWidth = 2 * unit;
      g.beginPath();
      g.arc(x, y, 9 * unit, 0, 2 * Math.PI);
      g.moveTo(x - 13 * unit, y); g.lineTo(x + 13 * unit, y);
      g.moveTo(x, y - 13 * unit); g.lineTo(x, y + 13 * unit);
      g.stroke();
      figure.dataset.answer = 'drawn';
    } else {
      figure.dataset.answer = 'outside';
      caption += '; the answer is out of view';
    }
  }
  figure.querySelector('figcaption').textContent = caption;
}

const drawViews = () => state.frames.forEach((f, index) => drawView(index));

// ---- the result: prompts, timings, grasps, the 3D scene

function renderPrompts() {
  const list = $('prompts');
  list.textContent = '';
  const prompts = state.summary ? state.summary.prompts : [];
  prompts.forEach((text, p) => {
    const item = document.createElement('li');
    item.dataset.prompt = p;
    item.classList.toggle('selected', p === state.prompt);
    const label = document.createElement('span');
    label.className = 'prompt-text';
    label.textContent = text;
    const answer = document.createElement('span');
    answer.className = 'answer';
    const result = state.result?.prompts?.find((r) => r.prompt_index === p);
    if (result && result.modes.length > 0) {
      const best = result.modes[0];
      answer.textContent = `answer ${vec(best.p_W)} m, relevancy ${fmt(best.relevancy, 2)}, ` +
                           `agreement ${fmt(result.agreement, 2)} of the views`;
      if (result.modes.length > 1) answer.textContent += `, ${result.modes.length - 1} other mode(s)`;
      item.dataset.agreement = result.agreement;
    } else if (result) {
      answer.textContent = 'no answer: the field holds no relevancy for it';
    } else {
      answer.textContent = 'waiting for the answer';
    }
    item.append(label, answer);
    item.addEventListener('click', () => selectPrompt(p));
    list.append(item);
  });
}

function renderTimings() {
  const body = $('timings').querySelector('tbody');
  body.textContent = '';
  const result = state.result;
  if (!result) { $('total-time').textContent = ''; return; }
  const total = Math.max(result.total_s, ...result.timings.map((t) => t.start_s + t.duration_s),
                         1e-6);
  for (const t of result.timings) {
    const row = body.insertRow();
    row.insertCell().textContent = t.stage;
    row.insertCell().textContent = fmt(t.start_s, 2);
    row.insertCell().textContent = fmt(t.duration_s, 3);
    const cell = row.insertCell();
    cell.className = 'bar-cell';
    const bar = document.createElement('div');
    bar.className = 'bar';
    const span = document.createElement('span');
    span.style.left = `${(100 * t.start_s) / total}%`;
    span.style.width = `${Math.max(0.5, (100 * t.duration_s) / total)}%`;
    bar.append(span);
    cell.append(bar);
  }
  $('total-time').textContent =
      `${fmt(result.total_s, 2)} s from the first frame to the result; ${result.frames_used} frames used`;
}

function renderGrasps() {
  const body = $('grasps').querySelector('tbody');
  body.textContent = '';
  const result = state.result;
  const prompt = result?.prompts?.find((r) => r.prompt_index === state.prompt);
  const order = prompt ? prompt.grasp_indices : [];
  scene3d.setGrasps(result ? result.grasps : [], order);
  state.stats.graspsDrawn = order.length;
  state.stats.chosenGrasp = order.length > 0 ? order[0] : -1;
  order.forEach((index, rank) => {
    const g = result.grasps[index];
    const row = body.insertRow();
    row.classList.toggle('chosen', rank === 0);
    row.dataset.grasp = index;
    for (const text of [rank + 1, fmt(g.relevancy, 2), fmt(g.quality, 2),
                        vec(g.X_WG.translation), fmt(g.width_m, 3)]) {
      row.insertCell().textContent = text;
    }
  });
  $('grasps-legend').textContent = !result ? '' : order.length === 0 ?
      'no grasps for this prompt' :
      `${order.length} ranked grasps for prompt ${state.prompt}: the chosen one in green, the ` +
      'others in blue; the answer in magenta, other modes in orange';
}

function renderScene() {
  const result = state.result;
  const prompt = result?.prompts?.find((r) => r.prompt_index === state.prompt);
  scene3d.setAnswer(prompt ? prompt.modes : []);
  scene3d.setCloud(state.cloud, state.prompt);
  state.stats.cloudPoints = state.cloud ? state.cloud.count : 0;
  state.stats.answerDrawn = !!(prompt && prompt.modes.length > 0);
  renderGrasps();
  const frames = [...state.frames.values()];
  scene3d.setCameras(frames);
  let center = null;
  if (state.cloud) {
    const box = scene3d.groups.cloud.children[0].geometry.boundingBox;
    center = box.getCenter(new THREE.Vector3());
  } else if (prompt && prompt.modes.length > 0) {
    const p = prompt.modes[0].p_W;
    center = new THREE.Vector3(p.x, p.y, p.z);
  }
  if (center) scene3d.frame(state.sessionId, center, frames);
  $('scene-note').textContent = state.cloud ?
      `(${state.cloud.count} points, coloured by prompt ${state.prompt}'s relevancy)` :
      state.cloudError;
  scene3d.render();
  $('scene').dataset.cloudPoints = String(state.stats.cloudPoints);
  $('scene').dataset.grasps = String(state.stats.graspsDrawn);
}

function selectPrompt(p) {
  state.prompt = p;
  renderPrompts();
  drawViews();
  renderScene();
}

async function loadCloud() {
  const result = state.result;
  if (!result || state.cloudFor === state.resultJson) return;
  state.cloudFor = state.resultJson;
  if (result.mode === 'GROUNDING_MODE_SINGLE_VIEW') {
    state.cloud = null;
    state.cloudError = '(single-view session: no field, so no cloud; the answer is the view\'s ' +
                       'point unprojected with its depth)';
    return;
  }
  try {
    const id = state.sessionId;
    const ply = await api(`/api/sessions/${id}/cloud.ply`, {binary: true});
    if (id !== state.sessionId) return;
    state.cloud = parsePly(ply);
    state.cloudError = '';
  } catch (e) {
    state.cloud = null;
    state.cloudError = `(no cloud: ${e.message})`;
  }
}

// ---- polling

function applySnapshot(snapshot) {
  state.summary = snapshot.summary;
  const s = snapshot.summary;
  $('session-title').textContent = `session ${s.session_id}`;
  $('session-state').textContent = `${shortState(s.state)}, ${shortMode(s.mode)}, ` +
      `${s.num_frames} frames${s.robot_id ? `, robot ${s.robot_id}` : ''}`;
  $('session-state').dataset.state = s.state;
  for (const f of snapshot.frames) {
    if (!state.frames.has(f.index)) {
      state.frames.set(f.index, f);
      viewFigure(f.index);
    }
  }
  const touched = new Set();
  for (const {event} of snapshot.events) {
    if (event.points) {
      const fp = event.points;
      state.points.set(`${fp.prompt_index}/${fp.frame_index}`, fp.points);
      touched.add(fp.frame_index);
    } else if (event.progress) {
      const p = event.progress;
      $('session-progress').textContent = p.stage === 'nerf' ?
          `nerf iteration ${p.iteration}/${p.total_iterations}` :
          `${p.stage}: ${p.frames_integrated} frames integrated`;
    } else if (event.cloud_ready) {
      $('session-progress').textContent = `point cloud of ${event.cloud_ready.num_points} points`;
    } else if (event.error) {
      const e = event.error;
      if (e.fatal) {
        $('session-error').hidden = false;
        $('session-error').textContent = `the session ended: ${e.message}`;
      }
    }
  }
  state.lastSeq = snapshot.last_seq;
  const j = snapshot.journal;
  $('session-journal').textContent = j && (j.errors > 0 || j.dropped > 0) ?
      `${j.errors} errors (refused frames, failed MLLM calls), ${j.dropped} events not kept` : '';
  const json = snapshot.result ? JSON.stringify(snapshot.result) : '';
  const changed = json !== state.resultJson;
  if (changed) {
    state.result = snapshot.result || null;
    state.resultJson = json;
  }
  if (!snapshot.result && snapshot.result_status &&
      finalStates.includes(s.state) && s.state !== 'SESSION_STATE_DONE') {
    $('session-error').hidden = false;
    $('session-error').textContent = snapshot.result_status.message;
  }
  renderPrompts();
  if (changed) {
    drawViews();
    renderTimings();
    if (state.result) $('session-progress').textContent = '';
    return loadCloud().then(renderScene);
  }
  touched.forEach(drawView);
  if (snapshot.frames.length > 0 && !state.result) renderScene();
  return Promise.resolve();
}

async function pollSession() {
  const id = state.sessionId;
  if (!id) return;
  let delay = 500;
  try {
    const snapshot = await api(`/api/sessions/${id}?after=${state.lastSeq}`);
    if (id !== state.sessionId) return;
    $('session-error').hidden = true;
    await applySnapshot(snapshot);
    // Finished sessions change only by an added prompt: looked at less often.
    if (finalStates.includes(snapshot.summary.state)) delay = 2000;
  } catch (e) {
    if (id !== state.sessionId) return;
    $('session-error').hidden = false;
    $('session-error').textContent = e.message;
    // A session named in the address may be about to start.
    delay = e.httpStatus === 404 ? 500 : 3000;
  }
  document.body.dataset.lastPoll = String(Date.now());
  state.polling = setTimeout(pollSession, delay);
}

function openSession(id) {
  if (state.polling) clearTimeout(state.polling);
  Object.assign(state, {sessionId: id, lastSeq: 0, summary: null, frames: new Map(),
                        points: new Map(), result: null, resultJson: '', prompt: 0,
                        cloud: null, cloudFor: '', cloudError: ''});
  $('views').textContent = '';
  renderScene();  // empty until the session's data come
  renderTimings();
  $('session-error').hidden = true;
  $('add-prompt-status').textContent = '';
  $('session').hidden = false;
  for (const row of $('sessions').querySelectorAll('tbody tr')) {
    row.classList.toggle('selected', row.dataset.session === id);
  }
  if (location.hash !== `#${id}`) history.replaceState(null, '', `${location.search}#${id}`);
  pollSession();
}

async function pollSessions() {
  try {
    const list = await api('/api/sessions');
    const body = $('sessions').querySelector('tbody');
    body.textContent = '';
    for (const s of list.sessions) {
      const row = body.insertRow();
      row.dataset.session = s.session_id;
      row.classList.toggle('selected', s.session_id === state.sessionId);
      for (const text of [s.session_id, shortState(s.state), shortMode(s.mode), s.num_frames,
                          s.prompts.length]) {
        row.insertCell().textContent = text;
      }
      row.title = s.prompts.join('\n');
      row.addEventListener('click', () => openSession(s.session_id));
    }
    $('sessions-empty').hidden = list.sessions.length > 0;
    $('server-status').textContent = `${list.sessions.length} session(s)`;
    const wanted = decodeURIComponent(location.hash.slice(1));
    // The session the address names (also one yet to start), else the newest.
    if (!state.sessionId && (wanted || list.sessions.length > 0)) {
      openSession(wanted || list.sessions[0].session_id);
    }
  } catch (e) {
    $('server-status').textContent = `cannot list the sessions: ${e.message}`;
  }
  setTimeout(pollSessions, 2000);
}

// ---- adding a prompt (AddPrompt, the same call as the gRPC API's)

$('add-prompt').addEventListener('submit', async (event) => {
  event.preventDefault();
  const text = $('add-prompt-text').value.trim();
  const id = state.sessionId;
  if (!text || !id) return;
  const status = $('add-prompt-status');
  const button = $('add-prompt-button');
  button.disabled = true;
  status.dataset.state = 'running';
  status.textContent = `asking the MLLM about ${state.frames.size} views, then refitting the field`;
  const started = performance.now();
  try {
    const added = await api(`/api/sessions/${id}/prompts`, {
      method: 'POST',
      headers: {'Content-Type': 'application/json'},
      body: JSON.stringify({prompt: text}),
    });
    if (id !== state.sessionId) return;
    for (const fp of added.points) state.points.set(`${fp.prompt_index}/${fp.frame_index}`, fp.points);
    state.summary.prompts = added.result.prompts.map((p) => p.prompt);
    state.result = added.result;
    state.resultJson = JSON.stringify(added.result);
    state.prompt = added.prompt_index;
    status.dataset.state = 'done';
    status.textContent = `prompt ${added.prompt_index} answered in ` +
                         `${fmt((performance.now() - started) / 1000, 1)} s`;
    $('add-prompt-text').value = '';
    renderPrompts();
    drawViews();
    renderTimings();
    await loadCloud();
    renderScene();
  } catch (e) {
    status.dataset.state = 'failed';
    status.textContent = `not added: ${e.message}`;
  } finally {
    button.disabled = false;
  }
});

// The session in the address's fragment (a link, or the browser's back and forward buttons).
window.addEventListener('hashchange', () => {
  const id = decodeURIComponent(location.hash.slice(1));
  if (id && id !== state.sessionId) openSession(id);
});

pollSessions();
