// Point2Act's grounding API from Node.js: reads a nerfstudio capture folder (transforms.json, or
// NeRF Blender's transforms_<split>.json) as the C++ client does (common/io/dataset.cc) and
// streams it to p2a-server on one Ground call, gathering the events as client/lib does. The
// API's schema is loaded from proto/ at run time (@grpc/proto-loader), with the proto's field
// names (X_WC, p_W) and enums as their names.
'use strict';

const fs = require('node:fs');
const path = require('node:path');
const grpc = require('@grpc/grpc-js');
const protoLoader = require('@grpc/proto-loader');

// The repository's proto/ (client/node/lib -> ../../../proto); P2A_PROTO_DIR overrides it.
const PROTO_DIR = process.env.P2A_PROTO_DIR || path.resolve(__dirname, '..', '..', '..', 'proto');
// 1280x720 PNG colour and 16-bit depth, with room to spare; a streamed point cloud passes the
// 4 MB default (the C++ client's limits).
const MAX_SEND_BYTES = 16 << 20;
const MAX_RECEIVE_BYTES = 64 << 20;
const MODES = {
  'rgbd': 'GROUNDING_MODE_RGBD',
  'rgb': 'GROUNDING_MODE_RGB',
  'single-view': 'GROUNDING_MODE_SINGLE_VIEW',
};

// A capture folder that cannot be read, or options that do not hold; the message names them.
class InputError extends Error {}

// The session failed: `code` is the gRPC status code (a number), `details` the server's reason.
class GroundingError extends Error {
  constructor(code, details) {
    const name = Object.keys(grpc.status).find((k) => grpc.status[k] === code) || String(code);
    super(`${name}: ${details}`);
    this.code = code;
    this.details = details;
  }
}

let api = null;
// point2act.v1's package definition, loaded once.
function loadApi() {
  if (api === null) {
    const file = path.join(PROTO_DIR, 'point2act', 'v1', 'grounding.proto');
    if (!fs.existsSync(file)) {
      throw new InputError(`the API's schema ${file} is missing (set P2A_PROTO_DIR to proto/)`);
    }
    const definition = protoLoader.loadSync(file, {
      keepCase: true, longs: String, enums: String, defaults: true, oneofs: true,
      includeDirs: [PROTO_DIR],
    });
    api = grpc.loadPackageDefinition(definition).point2act.v1;
  }
  return api;
}

// A per-frame value, else the top-level one, else `fallback` (nerfstudio's layout).
function number(frame, top, key, fallback) {
  for (const source of [frame, top]) {
    if (typeof source[key] === 'number') return source[key];
  }
  return fallback;
}

function pngSize(file) {
  const fd = fs.openSync(file, 'r');
  const head = Buffer.alloc(24);
  const n = fs.readSync(fd, head, 0, 24, 0);
  fs.closeSync(fd);
  if (n === 24 && head.toString('latin1', 1, 4) === 'PNG' && head.toString('latin1', 12, 16) === 'IHDR') {
    return [head.readUInt32BE(16), head.readUInt32BE(20)];
  }
  return null;
}

// (w, x, y, z) of a rotation matrix, with Eigen's algorithm (the C++ client's), normalised.
function quaternionFromRotation(r) {
  const trace = r[0][0] + r[1][1] + r[2][2];
  let q;
  if (trace > 0) {
    let t = Math.sqrt(trace + 1.0);
    const w = 0.5 * t;
    t = 0.5 / t;
    q = [w, (r[2][1] - r[1][2]) * t, (r[0][2] - r[2][0]) * t, (r[1][0] - r[0][1]) * t];
  } else {
    let i = 0;
    if (r[1][1] > r[0][0]) i = 1;
    if (r[2][2] > r[i][i]) i = 2;
    const j = (i + 1) % 3;
    const k = (j + 1) % 3;
    let t = Math.sqrt(r[i][i] - r[j][j] - r[k][k] + 1.0);
    q = [0, 0, 0, 0];
    q[1 + i] = 0.5 * t;
    t = 0.5 / t;
    q[0] = (r[k][j] - r[j][k]) * t;
    q[1 + j] = (r[j][i] + r[i][j]) * t;
    q[1 + k] = (r[k][i] + r[i][k]) * t;
  }
  const norm = Math.sqrt(q.reduce((s, c) => s + c * c, 0));
  return q.map((c) => c / norm);
}

// X_WC of a nerfstudio transform_matrix: camera-to-world with OpenGL axes (x right, y up,
// z back), turned to OpenCV axes (y down, z forward).
function poseFromOpenGl(m, where) {
  if (!Array.isArray(m) || m.length !== 4 ||
      m.some((row) => !Array.isArray(row) || row.length !== 4)) {
    throw new InputError(`${where}.transform_matrix must be a 4x4 array`);
  }
  if (m.some((row) => row.some((v) => typeof v !== 'number' || !Number.isFinite(v)))) {
    throw new InputError(`${where}.transform_matrix must hold finite numbers`);
  }
  if (Math.max(...m[3].map((v, i) => Math.abs(v - (i === 3 ? 1 : 0)))) > 1e-6) {
    throw new InputError(`${where}.transform_matrix: last row is [${m[3]}], expected [0, 0, 0, 1]`);
  }
  const r = [0, 1, 2].map((i) => [m[i][0], -m[i][1], -m[i][2]]);
  let error = 0;
  for (let i = 0; i < 3; ++i) {
    for (let j = 0; j < 3; ++j) {
      const dot = r[0][i] * r[0][j] + r[1][i] * r[1][j] + r[2][i] * r[2][j];
      error = Math.max(error, Math.abs(dot - (i === j ? 1 : 0)));
    }
  }
  const det = r[0][0] * (r[1][1] * r[2][2] - r[1][2] * r[2][1]) -
      r[0][1] * (r[1][0] * r[2][2] - r[1][2] * r[2][0]) +
      r[0][2] * (r[1][0] * r[2][1] - r[1][1] * r[2][0]);
  if (error > 1e-3 || det <= 0) {
    throw new InputError(`${where}.transform_matrix: the rotation block is not a rotation ` +
                         `(R^T R is ${error.toPrecision(3)} off the identity, determinant ` +
                         `${det.toPrecision(3)})`);
  }
  return {translation: [m[0][3], m[1][3], m[2][3]], quaternion: quaternionFromRotation(r)};
}

// Opens a nerfstudio / Blender capture folder: {directory, frames, scenario, hasDepth}.
// Throws InputError naming the file and the field.
function openCapture(directory, {split = 'train', skipMissing = false} = {}) {
  if (!fs.existsSync(directory) || !fs.statSync(directory).isDirectory()) {
    throw new InputError(`data set folder ${directory} does not exist`);
  }
  let file = path.join(directory, 'transforms.json');
  if (!fs.existsSync(file)) file = path.join(directory, `transforms_${split}.json`);
  if (!fs.existsSync(file)) {
    throw new InputError(`${directory}: not a nerfstudio data set (no transforms.json or ` +
                         `transforms_${split}.json); \`p2a dataset export\` turns the other ` +
                         'formats into one');
  }
  let top;
  try {
    top = JSON.parse(fs.readFileSync(file, 'utf8'));
  } catch (e) {
    throw new InputError(`${file} is not valid JSON: ${e.message}`);
  }
  if (top === null || typeof top !== 'object' || !Array.isArray(top.frames)) {
    throw new InputError(`${file}: field frames must be an array`);
  }
  const depthScale = number({}, top, 'depth_unit_scale_factor', 1e-3);
  if (!(depthScale > 0)) {
    throw new InputError(`${file}: depth_unit_scale_factor ${depthScale} is not positive`);
  }
  const frames = [];
  top.frames.forEach((f, i) => {
    const where = `${file}: frames[${i}]`;
    if (f === null || typeof f !== 'object' || typeof f.file_path !== 'string') {
      throw new InputError(`${where}.file_path must be a string`);
    }
    let colorPath = path.join(directory, f.file_path);
    if (!path.extname(colorPath)) colorPath += '.png';  // Blender files omit it
    if (!fs.existsSync(colorPath)) {
      if (skipMissing) return;
      throw new InputError(`${where}: missing image ${colorPath}`);
    }
    let depthPath = null;
    if (typeof f.depth_file_path === 'string') {
      depthPath = path.join(directory, f.depth_file_path);
      if (!fs.existsSync(depthPath)) throw new InputError(`${where}: missing depth image ${depthPath}`);
    }
    const pose = poseFromOpenGl(f.transform_matrix, where);
    let w = number(f, top, 'w', 0);
    let h = number(f, top, 'h', 0);
    if (w <= 0 || h <= 0) {
      const size = pngSize(colorPath);
      if (size === null) throw new InputError(`${where}: needs w and h (or a PNG image to read them from)`);
      [w, h] = size;
    }
    let fx = number(f, top, 'fl_x', 0);
    let fy = number(f, top, 'fl_y', 0);
    if (fx <= 0) {
      const angleX = number(f, top, 'camera_angle_x', 0);
      if (angleX <= 0) throw new InputError(`${where}: needs fl_x or camera_angle_x`);
      fx = 0.5 * w / Math.tan(0.5 * angleX);
    }
    if (fy <= 0) fy = fx;
    // Kept as float32, as the C++ reader keeps them; nerfstudio's pixel centres sit at +0.5,
    // OpenCV's at integers.
    const intrinsics = {
      width: Math.trunc(w), height: Math.trunc(h), fx: Math.fround(fx), fy: Math.fround(fy),
      cx: Math.fround(number(f, top, 'cx', 0.5 * w) - 0.5),
      cy: Math.fround(number(f, top, 'cy', 0.5 * h) - 0.5),
      k1: Math.fround(number(f, top, 'k1', 0)), k2: Math.fround(number(f, top, 'k2', 0)),
      p1: Math.fround(number(f, top, 'p1', 0)), p2: Math.fround(number(f, top, 'p2', 0)),
      k3: Math.fround(number(f, top, 'k3', 0)),
    };
    frames.push({
      id: path.basename(colorPath, path.extname(colorPath)), colorPath, depthPath,
      depthMetresPerUnit: depthScale, intrinsics, pose,
      timestampS: number(f, top, 'timestamp', i),
    });
  });
  if (frames.length === 0) throw new InputError(`${directory}: data set has no frames`);
  const scenarioPath = path.join(directory, 'scenario.json');
  let scenario = null;
  if (fs.existsSync(scenarioPath)) {
    try {
      scenario = JSON.parse(fs.readFileSync(scenarioPath, 'utf8'));
    } catch (e) {
      throw new InputError(`${scenarioPath} is not a point2act.v1.Scenario JSON file: ${e.message}`);
    }
  }
  return {directory, frames, scenario, hasDepth: frames.every((f) => f.depthPath !== null)};
}

// 'xmin,ymin,zmin,xmax,ymax,zmax' (metres in W) as a Workspace.
function parseWorkspace(text) {
  const v = text.split(',').map(Number);
  if (v.length !== 6 || v.some((x) => !Number.isFinite(x))) {
    throw new InputError(`workspace '${text}': expected six numbers xmin,ymin,zmin,xmax,ymax,zmax`);
  }
  if (!(v[0] < v[3] && v[1] < v[4] && v[2] < v[5])) {
    throw new InputError(`workspace '${text}': each min must be below its max`);
  }
  return {min: {x: v[0], y: v[1], z: v[2]}, max: {x: v[3], y: v[4], z: v[5]}};
}

// The SessionConfig for a capture, as `p2a ground` builds it: mode rgbd where every frame has
// depth (else rgb), workspace and simulated scene from scenario.json unless given. scenario.json
// is protobuf JSON: lowerCamelCase names, or the proto's.
function sessionConfig(capture, prompts, {mode, workspace, simulatedScene, options, sessionId} = {}) {
  if (!prompts || prompts.length === 0) throw new InputError('prompts: empty; give at least one prompt');
  if (prompts.length > 8) throw new InputError(`prompts: ${prompts.length} given, at most 8`);
  mode = mode || (capture.hasDepth ? 'rgbd' : 'rgb');
  if (!(mode in MODES)) throw new InputError(`mode '${mode}' is not one of ${Object.keys(MODES).join(', ')}`);
  const config = {prompts: [...prompts], mode: MODES[mode], session_id: sessionId || ''};
  const scene = capture.scenario && capture.scenario.scene;
  if (workspace !== undefined) {
    config.workspace = parseWorkspace(workspace);
  } else if (scene && scene.workspace) {
    config.workspace = scene.workspace;
  } else {
    throw new InputError(`workspace is required for ${capture.directory} (it has no scenario.json ` +
                         'to read it from): xmin,ymin,zmin,xmax,ymax,zmax metres');
  }
  if (simulatedScene !== undefined) {
    config.simulated_scene = simulatedScene;
  } else if (scene && typeof scene.name === 'string') {
    config.simulated_scene = scene.name;
  }
  if (options) config.options = options;
  return config;
}

// A client of the grounding service at HOST:PORT (plaintext).
function connect(address) {
  const {Grounding} = loadApi();
  return new Grounding(address, grpc.credentials.createInsecure(), {
    'grpc.max_send_message_length': MAX_SEND_BYTES,
    'grpc.max_receive_message_length': MAX_RECEIVE_BYTES,
  });
}

// The frame as sent: the image files' bytes as they are (PNG or JPEG colour, 16-bit depth PNG
// with the data set's depth unit), the pose, the camera, stamped with the sending time.
function frameMessage(index, record, withDepth) {
  const [tx, ty, tz] = record.pose.translation;
  const [qw, qx, qy, qz] = record.pose.quaternion;
  const frame = {
    index, color: fs.readFileSync(record.colorPath), capture_time_s: Date.now() / 1000,
    intrinsics: record.intrinsics,
    X_WC: {translation: {x: tx, y: ty, z: tz}, rotation: {w: qw, x: qx, y: qy, z: qz}},
  };
  if (withDepth) {
    frame.depth = {png: fs.readFileSync(record.depthPath), metres_per_unit: record.depthMetresPerUnit};
  }
  return frame;
}

const sleep = (ms) => new Promise((resolve) => setTimeout(resolve, ms));

// Streams the capture's frames (all, or frameIndices in that order) on one session. Resolves to
// {result, serverAddress, framesSent, points, frameErrors, cloudPoints, cloudPly}; rejects with
// InputError before anything is sent, or GroundingError with the server's code and message.
async function groundCapture(client, config, capture,
                             {frameIndices, intervalS = 0, connectTimeoutS = 10, timeoutS = 600,
                              onEvent} = {}) {
  const indices = frameIndices ? [...frameIndices] : capture.frames.map((_, i) => i);
  if (indices.length === 0) throw new InputError(`${capture.directory}: no frames to send`);
  const needsDepth = config.mode === 'GROUNDING_MODE_RGBD' || config.mode === 'GROUNDING_MODE_SINGLE_VIEW';
  for (const i of indices) {
    if (!(Number.isInteger(i) && i >= 0 && i < capture.frames.length)) {
      throw new InputError(`frameIndices: ${i} is out of range; ${capture.directory} has ` +
                           `${capture.frames.length} frames`);
    }
    if (needsDepth && !capture.frames[i].depthPath) {
      throw new InputError(`${capture.directory}: frame '${capture.frames[i].id}' has no depth, ` +
                           `which mode ${config.mode} needs (an RGB-only capture: use the rgb mode)`);
    }
  }
  config = {...config};
  if (!config.intrinsics) config.intrinsics = capture.frames[indices[0]].intrinsics;
  await new Promise((resolve, reject) => {
    client.waitForReady(Date.now() + connectTimeoutS * 1000, (error) => {
      if (error) {
        reject(new GroundingError(grpc.status.UNAVAILABLE,
                                  `grounding server not reachable within ${connectTimeoutS.toFixed(1)} s`));
      } else {
        resolve();
      }
    });
  });

  const out = {result: null, serverAddress: '', framesSent: 0, points: [], frameErrors: [],
               cloudPoints: -1, cloudPly: null};
  // The whole call ends with DEADLINE_EXCEEDED after timeoutS, whatever the server does.
  const call = client.Ground({deadline: Date.now() + timeoutS * 1000});
  let fatal = null;
  const finished = new Promise((resolve, reject) => {
    call.on('data', (event) => {
      switch (event.event) {
        case 'started': out.serverAddress = event.started.server_address; break;
        case 'points': out.points.push(event.points); break;
        case 'cloud_ready':
          out.cloudPoints = Number(event.cloud_ready.num_points);
          out.cloudPly = event.cloud_ready.ply;
          break;
        case 'result': out.result = event.result; break;
        case 'error':
          if (event.error.fatal) fatal = event.error; else out.frameErrors.push(event.error);
          break;
        default: break;
      }
      if (onEvent) onEvent(event);
    });
    call.on('error', (e) => reject(new GroundingError(e.code, e.details || e.message)));
    call.on('end', () => {
      if (out.result) {
        resolve(out);
      } else {
        reject(new GroundingError(grpc.status.INTERNAL,
                                  fatal ? fatal.message : 'the server ended the session without a result'));
      }
    });
  });
  // A stream the server ended stops the sending; `finished` says why.
  let broken = false;
  finished.catch(() => { broken = true; });
  // Waits for room in the stream's buffer, or for its end (a server that ended the call).
  const write = (request) => new Promise((resolve) => {
    if (call.write(request)) {
      resolve();
    } else {
      call.once('drain', resolve);
      finished.then(resolve, resolve);
    }
  });
  await write({config});
  const start = Date.now();
  for (let n = 0; n < indices.length && !broken; ++n) {
    if (n > 0 && intervalS > 0) await sleep(Math.max(0, start + n * intervalS * 1000 - Date.now()));
    await write({frame: frameMessage(n, capture.frames[indices[n]], needsDepth)});
    out.framesSent += 1;
  }
  if (!broken) {
    await write({end: {}});
    call.end();
  }
  return finished;
}

// The one-call helper: opens the folder, connects, grounds `prompts`, resolves to the result
// (see groundCapture). opts: split, skipMissing (the folder); mode, workspace, simulatedScene,
// options, sessionId (the config); frameIndices, intervalS, connectTimeoutS, timeoutS (default
// 600 s, the whole call), onEvent.
async function groundDataset(address, directory, prompts, opts = {}) {
  const capture = openCapture(directory, opts);
  const config = sessionConfig(capture, prompts, opts);
  const client = connect(address);
  try {
    return await groundCapture(client, config, capture, opts);
  } finally {
    client.close();
  }
}

// The result as `p2a ground` writes result.json: the proto's field names, zero values printed,
// unset messages left out.
function resultToJson(result) {
  return JSON.stringify(result, (key, value) => (value === null ? undefined : value), 2);
}

module.exports = {
  GroundingError, InputError, MODES, connect, groundCapture, groundDataset, loadApi,
  openCapture, parseWorkspace, poseFromOpenGl, quaternionFromRotation, resultToJson,
  sessionConfig,
};
