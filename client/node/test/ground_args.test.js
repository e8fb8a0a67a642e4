// The Node example's command line, which must parse as p2a's C++ parser does: an option that
// takes a value takes the next argument whatever it starts with, and --opt=value works too.
// Run: node --test test/
'use strict';

const assert = require('node:assert/strict');
const {spawnSync} = require('node:child_process');
const path = require('node:path');
const test = require('node:test');
const p2a = require('../lib/point2act.js');
const {parse, USAGE} = require('../examples/ground.js');

const EXAMPLE = path.join(__dirname, '..', 'examples', 'ground.js');
const REQUIRED = ['--server', '127.0.0.1:50051', '--dataset', 'scan', '--prompt', 'the cardboard bin'];
// docs/CLIENTS.md's `p2a ground` example on a real capture.
const README_WORKSPACE = '-0.3,-0.3,0.2,0.3,0.3,0.8';

test('the README workspace, as --workspace W and as --workspace=W', () => {
  for (const argv of [['--workspace', README_WORKSPACE], [`--workspace=${README_WORKSPACE}`]]) {
    const a = parse([...REQUIRED, ...argv]);
    assert.equal(a.workspace, README_WORKSPACE);
    assert.deepEqual(p2a.parseWorkspace(a.workspace),
                     {min: {x: -0.3, y: -0.3, z: 0.2}, max: {x: 0.3, y: 0.3, z: 0.8}});
  }
});

test('a value may start with a dash', () => {
  assert.equal(parse([...REQUIRED, '--interval', '-1']).interval, '-1');
  assert.equal(parse([...REQUIRED, '--voxel-size', '-.5'])['voxel-size'], '-.5');
  // As in p2a: the next argument is the value whatever it is.
  assert.deepEqual(parse([...REQUIRED, '--prompt', '-the lid']).prompt, ['the cardboard bin', '-the lid']);
  assert.equal(parse([...REQUIRED, '--out=--x']).out, '--x');
  assert.equal(parse([...REQUIRED, '--out', '-h']).out, '-h');
  // Read as --max-frames's value, then refused for what it is, not as a missing value.
  const run = spawnSync(process.execPath, [EXAMPLE, ...REQUIRED, '--max-frames', '-1'],
                        {encoding: 'utf8'});
  assert.equal(run.status, 2, run.stderr);
  assert.match(run.stderr, /^error: --max-frames: '-1' is not a positive integer/);
});

test('the help has one default format', () => {
  assert.match(USAGE, /--connect-timeout S {5}seconds to wait for the server \(default: 10\)/);
  assert.doesNotMatch(USAGE, /default [^:]/);
});
