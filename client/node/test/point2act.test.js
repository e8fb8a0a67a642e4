// Unit tests of the Node client's capture reader and config: pose conventions, intrinsics and
// the errors for bad folders (no server needed). Run: node --test test/
'use strict';

const assert = require('node:assert/strict');
const fs = require('node:fs');
const os = require('node:os');
const path = require('node:path');
const test = require('node:test');
const p2a = require('../lib/point2act.js');

const IDENTITY = [[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]];
// A PNG's signature and IHDR (1x1, 8-bit RGB): what the reader looks at.
const PNG = Buffer.from('89504e470d0a1a0a0000000d49484452000000010000000108020000009077', 'hex');

function capture(frames, {scenario, ...top} = {}) {
  const dir = fs.mkdtempSync(path.join(os.tmpdir(), 'p2a-node-'));
  fs.mkdirSync(path.join(dir, 'images'));
  fs.writeFileSync(path.join(dir, 'images', 'a.png'), PNG);
  fs.writeFileSync(path.join(dir, 'transforms.json'), JSON.stringify({...top, frames}));
  if (scenario) fs.writeFileSync(path.join(dir, 'scenario.json'), JSON.stringify(scenario));
  return dir;
}

test('quaternion of a quarter turn about z', () => {
  const q = p2a.quaternionFromRotation([[0, -1, 0], [1, 0, 0], [0, 0, 1]]);
  const want = [Math.SQRT1_2, 0, 0, Math.SQRT1_2];
  q.forEach((c, i) => assert.ok(Math.abs(c - want[i]) < 1e-15, `${q}`));
});

test('an OpenGL camera at the identity is a half turn about x in OpenCV axes', () => {
  const pose = p2a.poseFromOpenGl([[1, 0, 0, 0.5], [0, 1, 0, -0.25], [0, 0, 1, 2], [0, 0, 0, 1]], 'f');
  assert.deepEqual(pose.translation, [0.5, -0.25, 2]);
  assert.deepEqual(pose.quaternion.map(Math.abs), [0, 1, 0, 0]);
});

test('frame fields as the C++ reader reads them', () => {
  const dir = capture([{file_path: 'images/a.png', transform_matrix: IDENTITY, fl_x: 462.1,
                        cx: 320.5, cy: 180.5}], {w: 640, h: 360});
  const c = p2a.openCapture(dir);
  const k = c.frames[0].intrinsics;
  assert.deepEqual([k.width, k.height, k.cx, k.cy], [640, 360, 320, 180]);
  assert.equal(k.fx, Math.fround(462.1));
  assert.equal(k.fy, k.fx);
  assert.equal(c.hasDepth, false);
  const png = p2a.openCapture(capture([{file_path: 'images/a', transform_matrix: IDENTITY,
                                        camera_angle_x: 1}])).frames[0].intrinsics;
  assert.deepEqual([png.width, png.height], [1, 1]);
});

test('errors name the file and the field', () => {
  const cases = [
    [[{file_path: 'images/a.png', transform_matrix: [[2, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0],
                                                     [0, 0, 0, 1]], fl_x: 1}],
     /transforms\.json: frames\[0\]\.transform_matrix: the rotation block is not a rotation/],
    [[{file_path: 'images/a.png', transform_matrix: [[1]], fl_x: 1}],
     /frames\[0\]\.transform_matrix must be a 4x4 array/],
    [[{file_path: 'images/b.png', transform_matrix: IDENTITY, fl_x: 1}], /frames\[0\]: missing image/],
    [[{file_path: 'images/a.png', transform_matrix: IDENTITY}], /needs fl_x or camera_angle_x/],
    [[{transform_matrix: IDENTITY}], /frames\[0\]\.file_path must be a string/],
  ];
  for (const [frames, message] of cases) {
    assert.throws(() => p2a.openCapture(capture(frames)), (e) => e instanceof p2a.InputError &&
                  message.test(e.message));
  }
  assert.throws(() => p2a.openCapture('/no/such/folder'), /data set folder \/no\/such\/folder does not exist/);
  assert.throws(() => p2a.openCapture(fs.mkdtempSync(path.join(os.tmpdir(), 'p2a-node-'))),
                /not a nerfstudio data set/);
});

test('the config from scenario.json, and its errors', async () => {
  const scenario = {scene: {name: 'breakfast_table', workspace: {min: {x: 0.2, y: -0.25, z: 0},
                                                                 max: {x: 0.7, y: 0.25, z: 0.3}}}};
  const frames = [{file_path: 'images/a.png', transform_matrix: IDENTITY, fl_x: 1}];
  const c = p2a.openCapture(capture(frames, {scenario}));
  const config = p2a.sessionConfig(c, ['the mug']);
  assert.equal(config.mode, 'GROUNDING_MODE_RGB');  // no depth
  assert.equal(config.simulated_scene, 'breakfast_table');
  assert.equal(config.workspace.max.z, 0.3);
  const bare = p2a.openCapture(capture(frames));
  assert.throws(() => p2a.sessionConfig(bare, ['x']), /workspace is required/);
  assert.throws(() => p2a.sessionConfig(bare, [], {workspace: '0,0,0,1,1,1'}), /prompts: empty/);
  assert.throws(() => p2a.sessionConfig(bare, ['x'], {workspace: '0,0,0,1,-1,1'}),
                /each min must be below its max/);
  assert.throws(() => p2a.sessionConfig(bare, ['x'], {workspace: '0,0,0,1,1,1', mode: 'depth'}),
                /mode 'depth' is not one of/);
  const rgbd = p2a.sessionConfig(bare, ['x'], {workspace: '0,0,0,1,1,1', mode: 'rgbd'});
  await assert.rejects(p2a.groundCapture(null, rgbd, bare), /has no depth, which mode GROUNDING_MODE_RGBD/);
});
