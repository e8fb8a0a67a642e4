#!/usr/bin/env node
// Grounds prompts in a recorded capture folder (nerfstudio transforms.json, e.g. what
// `p2a-sim render` writes) on p2a-server, from Node.js: prints each prompt's answer and the
// ranked grasps, and writes OUT/result.json (the GroundingResult as protobuf JSON with the
// proto's field names, as `p2a ground` writes it). Exit codes: 0 done, 1 failed (the reason on
// stderr), 2 bad arguments.
'use strict';

const fs = require('node:fs');
const path = require('node:path');
const {parseArgs} = require('node:util');
const p2a = require('../lib/point2act.js');

const USAGE = `usage: ground.js --server HOST:PORT --dataset DIR --prompt TEXT [--prompt TEXT ...] [options]

Grounds the prompts in a nerfstudio capture folder on p2a-server and writes OUT/result.json.

options:
  --server HOST:PORT      the grounding server (required)
  --dataset DIR           the capture folder, nerfstudio transforms.json (required)
  --prompt TEXT           what to ground; repeat for up to 8 prompts (required)
  --mode M                rgbd, rgb or single-view (default: rgbd where every frame has depth)
  --workspace xmin,ymin,zmin,xmax,ymax,zmax
                          the box to reconstruct, metres in W (default: DIR/scenario.json's)
  --simulated-scene NAME  the simulated scene for the oracle MLLM (default: DIR/scenario.json's)
  --out DIR               where result.json goes, created (default: out/ground-node)
  --interval S            seconds between frames, a live scan's pace (default: 0)
  --stride K              send every K-th frame (default: 1)
  --max-frames N          send at most N frames
  --split S               Blender folders: transforms_<S>.json (default: train)
  --max-grasps N          ranked grasps (default: the server's, 10)
  --max-modes N           relevant points per prompt (default: the server's, 3)
  --voxel-size M          RGB-D voxel edge, metres (default: the server's, 0.002)
  --top N                 grasps printed per prompt (default: 5)
  --connect-timeout S     seconds to wait for the server (default: 10)
  -h, --help              this help`;

function usageError(message) {
  process.stderr.write(`error: ${message}\n${USAGE}\n`);
  process.exit(2);
}

function positive(name, text, integer) {
  const v = Number(text);
  if (!Number.isFinite(v) || v <= 0 || (integer && !Number.isInteger(v))) {
    usageError(`--${name}: '${text}' is not a positive ${integer ? 'integer' : 'number'}`);
  }
  return v;
}

const OPTIONS = {
  'server': {type: 'string'}, 'dataset': {type: 'string'},
  'prompt': {type: 'string', multiple: true}, 'mode': {type: 'string'},
  'workspace': {type: 'string'}, 'simulated-scene': {type: 'string'},
  'out': {type: 'string', default: 'out/ground-node'}, 'interval': {type: 'string'},
  'stride': {type: 'string'}, 'max-frames': {type: 'string'}, 'split': {type: 'string'},
  'max-grasps': {type: 'string'}, 'max-modes': {type: 'string'},
  'voxel-size': {type: 'string'}, 'top': {type: 'string'},
  'connect-timeout': {type: 'string'}, 'help': {type: 'boolean', short: 'h'},
};

// argv with every `--opt VALUE` of an option that takes a value written `--opt=VALUE`, so that
// such an option takes the next argument whatever it starts with, as p2a's C++ parser and the
// Python example do: parseArgs alone refuses a value that starts with '-', such as the README's
// `-0.3,-0.3,0.2,0.3,0.3,0.8`, as "ambiguous".
function joinValues(argv) {
  const joined = [];
  for (let i = 0; i < argv.length; ++i) {
    const name = argv[i].startsWith('--') ? argv[i].slice(2) : null;
    if (name && OPTIONS[name]?.type === 'string' && i + 1 < argv.length) {
      joined.push(`${argv[i]}=${argv[++i]}`);
    } else {
      joined.push(argv[i]);
    }
  }
  return joined;
}

// The options of argv (process.argv.slice(2)); on --help prints the help and exits with 0, on
// bad arguments prints the error and the help and exits with 2.
function parse(argv) {
  let parsed;
  try {
    parsed = parseArgs({
      args: joinValues(argv), strict: true, allowPositionals: false, options: OPTIONS,
    }).values;
  } catch (e) {
    usageError(e.message);
  }
  if (parsed.help) {
    process.stdout.write(`${USAGE}\n`);
    process.exit(0);
  }
  for (const required of ['server', 'dataset', 'prompt']) {
    if (parsed[required] === undefined) usageError(`--${required} is required`);
  }
  if (parsed.mode !== undefined && !(parsed.mode in p2a.MODES)) {
    usageError(`--mode: '${parsed.mode}' is not one of ${Object.keys(p2a.MODES).join(', ')}`);
  }
  return parsed;
}

async function main() {
  const a = parse(process.argv.slice(2));
  const options = {stream_point_cloud: false};
  if (a['max-grasps'] !== undefined) options.max_grasps = positive('max-grasps', a['max-grasps'], true);
  if (a['max-modes'] !== undefined) options.max_modes = positive('max-modes', a['max-modes'], true);
  if (a['voxel-size'] !== undefined) options.voxel_size_m = positive('voxel-size', a['voxel-size'], false);
  const stride = a.stride === undefined ? 1 : positive('stride', a.stride, true);
  const maxFrames = a['max-frames'] === undefined ? Infinity : positive('max-frames', a['max-frames'], true);
  const interval = a.interval === undefined ? 0 : Number(a.interval);
  if (!(interval >= 0)) usageError(`--interval: '${a.interval}' is not a number of seconds >= 0`);
  const top = a.top === undefined ? 5 : positive('top', a.top, true);
  const connectTimeoutS = a['connect-timeout'] === undefined ? 10 :
    positive('connect-timeout', a['connect-timeout'], false);

  const onEvent = (event) => {
    if (event.event === 'started') {
      process.stderr.write(`session ${event.started.session_id} started\n`);
    } else if (event.event === 'points') {
      process.stderr.write(`[${event.time_s.toFixed(2).padStart(7)} s] MLLM frame ` +
                           `${event.points.frame_index}, prompt ${event.points.prompt_index}: ` +
                           `${event.points.points.length} point(s)\n`);
    } else if (event.event === 'error') {
      process.stderr.write(`[${event.time_s.toFixed(2).padStart(7)} s] server: ${event.error.message}\n`);
    }
  };

  let grounded;
  let client = null;
  try {
    const capture = p2a.openCapture(a.dataset, {split: a.split || 'train'});
    const frameIndices = capture.frames.map((_, i) => i).filter((i) => i % stride === 0)
        .slice(0, maxFrames);
    const config = p2a.sessionConfig(capture, a.prompt, {
      mode: a.mode, workspace: a.workspace, simulatedScene: a['simulated-scene'], options,
    });
    client = p2a.connect(a.server);
    grounded = await p2a.groundCapture(client, config, capture,
                                       {frameIndices, intervalS: interval, connectTimeoutS, onEvent});
  } catch (e) {
    if (!(e instanceof p2a.InputError || e instanceof p2a.GroundingError)) throw e;
    process.stderr.write(`error: ${e.message}\n`);
    return 1;
  } finally {
    if (client) client.close();
  }

  const r = grounded.result;
  const f = (v) => v.toFixed(3).padStart(6);
  console.log(`session ${r.session_id}: ${r.frames_used} frames used, ${r.mode}, ` +
              `${r.total_s.toFixed(2)} s from the first frame to the result`);
  for (const p of r.prompts) {
    console.log(`prompt ${p.prompt_index} "${p.prompt}"`);
    if (p.modes.length > 0) {
      const q = p.modes[0].p_W;
      console.log(`  answer (${f(q.x)}, ${f(q.y)}, ${f(q.z)}) m, relevancy ` +
                  `${p.modes[0].relevancy.toFixed(2)}, agreement ${p.agreement.toFixed(2)} of the views`);
    }
    p.grasp_indices.slice(0, top).forEach((g, rank) => {
      const grasp = r.grasps[g];
      const t = grasp.X_WG.translation;
      console.log(`  ${String(rank + 1).padStart(4)}  quality ${grasp.quality.toFixed(2)}  relevancy ` +
                  `${grasp.relevancy.toFixed(2)}  contact (${f(t.x)}, ${f(t.y)}, ${f(t.z)}) m  ` +
                  `width ${grasp.width_m.toFixed(3)} m`);
    });
  }
  fs.mkdirSync(a.out, {recursive: true});
  const file = path.join(a.out, 'result.json');
  fs.writeFileSync(file, p2a.resultToJson(r));
  console.log(`wrote ${file}`);
  return 0;
}

// Run as a program; required (by the tests), it only exports its parser.
if (require.main === module) {
  main().then((code) => { process.exitCode = code; }, (e) => {
    process.stderr.write(`error: ${e.stack || e}\n`);
    process.exitCode = 1;
  });
}

module.exports = {parse, USAGE};
