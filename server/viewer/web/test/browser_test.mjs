// The viewer's browser test (ctest viewer_browser_test): p2a-proxy (oracle MLLM) and p2a-server
// with --viewer-listen on loopback, finished simulated sessions grounded by `p2a ground` on a
// `p2a-sim render` scan (RGB-D with one prompt, RGB-D with two, single view; RGB with --rgb), then headless
// Chromium (Debian's, driven by playwright-core) opens the page and checks what it draws: the
// thumbnails with the MLLM's points and the projected answer, the cloud and the chosen grasp
// (DOM, and pixels read back from the canvases), the timings and the agreement, that the page
// shows the numbers the gRPC API returned, and that adding a prompt from the page answers it. A
// second server with --tokens checks that the viewer asks for the token. Screenshots go to --out.
//
// Usage: node browser_test.mjs --bin BUILD/bin --out DIR [--chromium /usr/bin/chromium]
//                              [--rgb] [--rgb-iterations N] [--rgb-rays N]
import {execFileSync, spawn} from 'node:child_process';
import fs from 'node:fs';
import https from 'node:https';
import os from 'node:os';
import path from 'node:path';
import {chromium} from 'playwright-core';

const args = process.argv.slice(2);
const option = (name, fallback) => {
  const i = args.indexOf(`--${name}`);
  return i >= 0 && i + 1 < args.length ? args[i + 1] : fallback;
};
const bin = option('bin');
const out = option('out');
const chromiumPath = option('chromium', '/usr/bin/chromium');
const rgbIterations = option('rgb-iterations', '30');
const rgbRays = option('rgb-rays', '512');  // the server's rays per batch, with --rgb
// RGB mode (the NeRF field): with --rgb (ctest passes it), at --rgb-rays rays a batch.
const withRgb = args.includes('--rgb');
if (!bin || !out) {
  console.error('usage: browser_test.mjs --bin BUILD/bin --out DIR [--chromium PATH]');
  process.exit(2);
}
for (const tool of ['p2a-server', 'p2a-proxy', 'p2a', 'p2a-sim']) {
  if (!fs.existsSync(path.join(bin, tool))) {
    console.error(`browser_test: ${path.join(bin, tool)} is missing; build it first`);
    process.exit(1);
  }
}
if (!fs.existsSync(chromiumPath)) {
  console.error(`browser_test: no Chromium at ${chromiumPath}; scripts/setup installs Debian's`);
  process.exit(1);
}
fs.rmSync(out, {recursive: true, force: true});
fs.mkdirSync(out, {recursive: true});

const started = Date.now();
const log = (...m) => console.log(`[${((Date.now() - started) / 1000).toFixed(1)} s]`, ...m);
let failures = 0;
function check(ok, what) {
  if (ok) {
    log(`ok: ${what}`);
  } else {
    ++failures;
    log(`FAILED: ${what}`);
  }
}

const children = [];
function stopAll() {
  for (const child of children) {
    if (child.exitCode === null) child.kill('SIGTERM');
  }
}
process.on('exit', stopAll);

// A long-running process whose log is kept in OUT/NAME.log; resolves with the first match of
// `ready` in its output.
function startProcess(name, argv, ready) {
  const child = spawn(path.join(bin, argv[0]), argv.slice(1), {stdio: ['ignore', 'pipe', 'pipe']});
  children.push(child);
  const file = fs.createWriteStream(path.join(out, `${name}.log`));
  let text = '';
  return new Promise((resolve, reject) => {
    const timer = setTimeout(() => reject(new Error(`${name}: not ready in 60 s:\n${text}`)), 60000);
    const onData = (chunk) => {
      file.write(chunk);
      text += chunk;
      const m = text.match(ready);
      if (m) {
        clearTimeout(timer);
        resolve(m);
      }
    };
    child.stdout.on('data', onData);
    child.stderr.on('data', onData);
    child.on('exit', (code) => reject(new Error(`${name} exited (${code}):\n${text}`)));
  });
}

// A command to its end; rejects on a non-zero exit, with its output.
function run(name, argv) {
  const child = spawn(path.join(bin, argv[0]), argv.slice(1), {stdio: ['ignore', 'pipe', 'pipe']});
  children.push(child);
  let text = '';
  child.stdout.on('data', (c) => { text += c; });
  child.stderr.on('data', (c) => { text += c; });
  return new Promise((resolve, reject) => {
    child.on('exit', (code) => {
      fs.writeFileSync(path.join(out, `${name}.log`), text);
      if (code === 0) resolve(text);
      else reject(new Error(`${argv.join(' ')} exited with ${code}:\n${text}`));
    });
  });
}

const mug = 'the handle of the red mug';
const milk = 'the cap of the milk bottle';
const spoon = 'the bowl of the spoon';

async function main() {
  log('rendering the scan (p2a-sim render)');
  await run('render', ['p2a-sim', 'render', '--scenario', 'breakfast_table', '--out',
                       path.join(out, 'scan')]);
  const proxy = await startProcess(
      'proxy', ['p2a-proxy', '--listen', '127.0.0.1:0', '--backend', 'oracle',
                '--oracle-latency', '0.05'],
      /serving point2act\.v1\.Pointing on port (\d+)/);
  const server = await startProcess(
      'server', ['p2a-server', '--listen', '127.0.0.1:0', '--pointing-proxy',
                 `127.0.0.1:${proxy[1]}`, '--viewer-listen', '127.0.0.1:0',
                 ...(withRgb ? ['--rgb-rays', rgbRays] : [])],
      /Grounding on port (\d+)[\s\S]*viewer on (http:\/\/\S+\/)/);
  const grpcPort = server[1];
  const viewer = server[2];
  log(`server on port ${grpcPort}, viewer at ${viewer}`);

  const ground = (id, extra) => run(`ground-${id}`, [
    'p2a', 'ground', '--server', `127.0.0.1:${grpcPort}`, '--dataset', path.join(out, 'scan'),
    '--session-id', id, '--out', path.join(out, id), '--progress', 'lines', ...extra]);
  log('grounding the sessions (p2a ground)');
  await ground('rgbd', ['--prompt', mug]);
  await Promise.all([
    ground('two-prompts', ['--prompt', mug, '--prompt', milk, '--voxel-size', '0.004']),
    ground('single-view', ['--prompt', mug, '--mode', 'single-view']),
  ]);
  if (withRgb) {
    await ground('rgb', ['--prompt', mug, '--mode', 'rgb', '--nerf-iterations', rgbIterations,
                         '--max-frames', '6']);
  }
  log('sessions done');

  await checkErrors(viewer);

  const userDataDir = fs.mkdtempSync(path.join(os.tmpdir(), 'p2a-viewer-chromium-'));
  const context = await chromium.launchPersistentContext(userDataDir, {
    executablePath: chromiumPath,
    headless: true,
    viewport: {width: 1500, height: 1150},
    args: ['--headless', '--no-sandbox', '--disable-gpu', '--disable-quic', '--no-first-run',
           '--disable-background-networking', '--disable-component-update', '--disable-sync'],
  });
  try {
    const page = context.pages()[0] || await context.newPage();
    const pageErrors = [];
    page.on('pageerror', (e) => pageErrors.push(e.message));
    page.on('console', (m) => { if (m.type() === 'error') pageErrors.push(m.text()); });
    await checkLive(page, viewer, ground);
    // Its page asked for the session before it existed: 404s, logged by Chromium, expected.
    pageErrors.length = 0;
    await checkRgbd(page, viewer);
    await checkTwoPrompts(page, viewer);
    await checkSingleView(page, viewer);
    if (withRgb) await checkRgb(page, viewer);
    check(pageErrors.length === 0, `no script errors on the page ${JSON.stringify(pageErrors)}`);
  } finally {
    await context.close();
    fs.rmSync(userDataDir, {recursive: true, force: true});
  }
  await checkTokens(proxy[1]);
}

// The page's state once the session's result, thumbnails and (unless single view) cloud are in.
async function openSession(page, viewer, id, {cloud = true} = {}) {
  await page.goto(`${viewer}#${id}`);
  await page.waitForFunction((id) => window.p2aViewer?.sessionId === id && window.p2aViewer.result,
                             id, {timeout: 30000});
  await page.waitForFunction(() => [...document.querySelectorAll('.view img')].every(
      (img) => img.complete && img.naturalWidth > 0) &&
      document.querySelectorAll('.view').length > 0, null, {timeout: 30000});
  if (cloud) {
    await page.waitForFunction(() => Number(document.getElementById('scene').dataset.cloudPoints) > 0,
                               null, {timeout: 30000});
  }
}

// Pixels of the page's canvases: in the 3D view, those unlike the background, the chosen grasp's
// green and the answer's magenta; in the thumbnails' overlays, the points' yellow and the
// answer's magenta.
function canvasPixels(page) {
  return page.evaluate(() => {
    const scene = document.getElementById('scene');
    const copy = document.createElement('canvas');
    copy.width = scene.width;
    copy.height = scene.height;
    const g = copy.getContext('2d');
    g.drawImage(scene, 0, 0);
    const d = g.getImageData(0, 0, copy.width, copy.height).data;
    let lit = 0, green = 0, magenta = 0;
    for (let i = 0; i < d.length; i += 4) {
      const [r, gg, b] = [d[i], d[i + 1], d[i + 2]];
      if (Math.abs(r - 0x1e) + Math.abs(gg - 0x22) + Math.abs(b - 0x28) > 30) ++lit;
      if (gg > 200 && r < 120 && b < 150) ++green;
      if (r > 200 && gg < 120 && b > 200) ++magenta;
    }
    let yellow = 0, ringMagenta = 0;
    for (const overlay of document.querySelectorAll('.view canvas')) {
      const o = overlay.getContext('2d').getImageData(0, 0, overlay.width, overlay.height).data;
      for (let i = 0; i < o.length; i += 4) {
        if (o[i + 3] < 128) continue;
        if (o[i] > 200 && o[i + 1] > 180 && o[i + 2] < 90) ++yellow;
        if (o[i] > 200 && o[i + 1] < 120 && o[i + 2] > 200) ++ringMagenta;
      }
    }
    return {lit, green, magenta, yellow, ringMagenta, total: copy.width * copy.height};
  });
}

const viewStats = (page) => page.evaluate(() => {
  const views = [...document.querySelectorAll('.view')];
  return {
    views: views.length,
    withPoints: views.filter((v) => Number(v.dataset.points) > 0).length,
    answers: views.filter((v) => v.dataset.answer === 'drawn').length,
  };
});

const closeTo = (a, b) => Math.abs(a - b) < 1e-9;

async function checkRgbd(page, viewer) {
  log('session rgbd (RGB-D, one prompt, then a prompt added from the page)');
  await openSession(page, viewer, 'rgbd');
  const ids = await page.$$eval('#sessions tbody tr', (rows) => rows.map((r) => r.dataset.session));
  check(['rgbd', 'two-prompts', 'single-view'].every((id) => ids.includes(id)),
        `the session list holds every session (${ids.join(', ')})`);
  const views = await viewStats(page);
  check(views.views === 10, `10 thumbnails (${views.views})`);
  check(views.withPoints >= 5, `the MLLM's points on the thumbnails (${views.withPoints} of 10)`);
  check(views.answers >= 3, `the 3D answer projected into views (${views.answers})`);
  const pixels = await canvasPixels(page);
  check(pixels.lit > 0.1 * pixels.total, `the 3D view shows the cloud (${pixels.lit} lit pixels)`);
  const withoutGrasps = await page.evaluate(() => {
    const {scene} = window.p2aViewer;
    scene.groups.grasps.visible = false;
    scene.render();
    return true;
  }).then(() => canvasPixels(page));
  await page.evaluate(() => {
    window.p2aViewer.scene.groups.grasps.visible = true;
    window.p2aViewer.scene.render();
  });
  check(pixels.green - withoutGrasps.green > 30,
        `the chosen grasp drawn in green (${pixels.green} pixels, ${withoutGrasps.green} without ` +
        'the grasps)');
  check(pixels.magenta > 10, `the answer drawn in 3D (${pixels.magenta} pixels)`);
  check(pixels.yellow > 50 && pixels.ringMagenta > 50,
        `points and answers drawn on the thumbnails (${pixels.yellow} yellow, ` +
        `${pixels.ringMagenta} magenta pixels)`);

  // The page shows what the gRPC API returned: p2a ground's result.json came from the stream.
  const api = JSON.parse(fs.readFileSync(path.join(out, 'rgbd', 'result.json'), 'utf8'));
  const shown = await page.evaluate(() => ({
    result: window.p2aViewer.result,
    cloud: window.p2aViewer.cloud.count,
    chosen: window.p2aViewer.stats.chosenGrasp,
    grasps: document.querySelectorAll('#grasps tbody tr').length,
    chosenRows: document.querySelectorAll('#grasps tbody tr.chosen').length,
    timings: document.querySelectorAll('#timings tbody tr').length,
    answer: document.querySelector('#prompts li .answer').textContent,
  }));
  const a = api.prompts[0].modes[0].p_W, b = shown.result.prompts[0].modes[0].p_W;
  check(closeTo(a.x, b.x) && closeTo(a.y, b.y) && closeTo(a.z, b.z),
        `the page's answer is the API's (${JSON.stringify(b)})`);
  check(closeTo(api.prompts[0].agreement, shown.result.prompts[0].agreement) &&
        shown.answer.includes(`agreement ${api.prompts[0].agreement.toFixed(2)}`),
        `the agreement score shown (${shown.answer})`);
  check(shown.chosen === api.prompts[0].grasp_indices[0] && shown.chosenRows === 1 &&
        shown.grasps === api.prompts[0].grasp_indices.length,
        `the ranked grasps with the API's best one highlighted (${shown.grasps} rows)`);
  check(shown.timings === api.timings.length && shown.timings >= 5,
        `per-stage timings (${shown.timings} stages)`);
  const groundLog = fs.readFileSync(path.join(out, 'ground-rgbd.log'), 'utf8');
  const points = Number((groundLog.match(/point cloud of (\d+) points/) || [])[1]);
  check(shown.cloud === points, `the whole cloud drawn (${shown.cloud} of ${points} points)`);
  await page.screenshot({path: path.join(out, 'viewer_rgbd.png'), fullPage: true});

  log(`adding "${spoon}" from the page`);
  await page.fill('#add-prompt-text', spoon);
  await page.click('#add-prompt-button');
  await page.waitForFunction(
      () => ['done', 'failed'].includes(document.getElementById('add-prompt-status').dataset.state),
      null, {timeout: 90000});
  const status = await page.textContent('#add-prompt-status');
  check(status.startsWith('prompt 1 answered'), `the prompt was added (${status})`);
  await page.waitForFunction(() => window.p2aViewer.cloud?.relevancy.length === 2, null,
                             {timeout: 30000});
  const after = await page.evaluate(() => ({
    prompts: [...document.querySelectorAll('#prompts li')].map((li) => li.textContent),
    selected: window.p2aViewer.prompt,
    chosen: window.p2aViewer.stats.chosenGrasp,
  }));
  check(after.prompts.length === 2 && after.prompts[1].includes(spoon) &&
        after.prompts[1].includes('answer ('),
        `the new answer is shown (${after.prompts[1]})`);
  const served = await (await fetch(`${viewer}api/sessions/rgbd/result`)).json();
  check(served.prompts.length === 2 && served.prompts[1].prompt === spoon &&
        after.chosen === served.prompts[1].grasp_indices[0],
        'GetResult\'s result has the added prompt, and its best grasp is the one drawn');
  const addedViews = await viewStats(page);
  check(addedViews.withPoints >= 3, `the new prompt's points on the thumbnails ` +
        `(${addedViews.withPoints} views)`);
  const added = await canvasPixels(page);
  check(added.lit > 0.1 * added.total && added.green > 30,
        `the cloud and grasp redrawn for the new prompt (${added.lit} lit, ${added.green} green)`);
  await page.screenshot({path: path.join(out, 'viewer_added_prompt.png'), fullPage: true});
}

// A session opened while its scan streams in: thumbnails and points appear before the result.
async function checkLive(page, viewer, ground) {
  log('session live (watched while p2a ground streams it, a frame every 1.5 s)');
  // The page is open on the session before it starts.
  await page.goto(`${viewer}#live`);
  await page.waitForFunction(() => window.p2aViewer?.sessionId === 'live');
  const grounding = ground('live', ['--prompt', mug, '--interval', '1.5', '--max-frames', '8',
                                    '--voxel-size', '0.004']);
  await page.waitForFunction(() => document.querySelectorAll('.view[data-points]').length >= 2 &&
      [...document.querySelectorAll('.view')].some((v) => Number(v.dataset.points) > 0),
                             null, {timeout: 20000});
  const early = await page.evaluate(() => ({
    views: document.querySelectorAll('.view').length,
    state: document.getElementById('session-state').dataset.state,
    result: !!window.p2aViewer.result,
  }));
  check(!early.result && early.state === 'SESSION_STATE_CAPTURING' && early.views < 8,
        `thumbnails with points while the scan goes on (${early.views} of 8 views, ${early.state})`);
  await grounding;
  await page.waitForFunction(() => window.p2aViewer.result &&
      Number(document.getElementById('scene').dataset.cloudPoints) > 0, null, {timeout: 30000});
  const late = await viewStats(page);
  check(late.views === 8 && late.answers > 0,
        `then the result, drawn without reloading (${late.views} views, ${late.answers} answers)`);
}

async function checkTwoPrompts(page, viewer) {
  log('session two-prompts (RGB-D, two prompts)');
  await openSession(page, viewer, 'two-prompts');
  const prompts = await page.$$eval('#prompts li', (items) => items.map((li) => li.textContent));
  check(prompts.length === 2 && prompts.every((p) => p.includes('answer (')),
        `both prompts answered (${prompts.length})`);
  await page.click('#prompts li[data-prompt="1"]');
  const legend = await page.textContent('#grasps-legend');
  const pixels = await canvasPixels(page);
  const note = await page.textContent('#scene-note');
  check(note.includes("prompt 1's relevancy") && pixels.lit > 0.05 * pixels.total,
        `the cloud coloured by prompt 1 (${note})`);
  check(legend.includes('prompt 1') || legend.includes('no grasps'),
        `the grasps of prompt 1 (${legend})`);
  await page.screenshot({path: path.join(out, 'viewer_two_prompts.png'), fullPage: true});
}

async function checkSingleView(page, viewer) {
  log('session single-view');
  await openSession(page, viewer, 'single-view', {cloud: false});
  await page.waitForFunction(() => document.getElementById('scene-note').textContent.length > 0);
  const note = await page.textContent('#scene-note');
  const views = await viewStats(page);
  const pixels = await canvasPixels(page);
  check(note.includes('single-view'), `no cloud, said why (${note})`);
  check(views.views === 10 && views.answers >= 1,
        `thumbnails with the answer projected (${views.answers} views)`);
  check(pixels.magenta > 10, `the answer drawn in 3D (${pixels.magenta} pixels)`);
  await page.screenshot({path: path.join(out, 'viewer_single_view.png'), fullPage: true});
}

async function checkRgb(page, viewer) {
  log('session rgb (the NeRF field)');
  await openSession(page, viewer, 'rgb');
  const shown = await page.evaluate(() => ({
    cloud: window.p2aViewer.cloud.count,
    mode: window.p2aViewer.result.mode,
  }));
  const pixels = await canvasPixels(page);
  check(shown.mode === 'GROUNDING_MODE_RGB' && shown.cloud > 1000 && pixels.lit > 0.02 * pixels.total,
        `the RGB field's cloud drawn (${shown.cloud} points, ${pixels.lit} lit pixels)`);
  await page.screenshot({path: path.join(out, 'viewer_rgb.png'), fullPage: true});
}

// Bad requests get the API's errors, as JSON with the gRPC code's name.
async function checkErrors(viewer) {
  const unknown = await fetch(`${viewer}api/sessions/no-such-session`);
  const unknownBody = await unknown.json();
  check(unknown.status === 404 && unknownBody.status === 'NOT_FOUND',
        `an unknown session is 404 NOT_FOUND (${unknownBody.message})`);
  // Writes carry the token the page holds, as the page's own script sends it.
  const page = await (await fetch(viewer)).text();
  const writeToken = (page.match(/<meta name="p2a-write-token" content="([0-9a-f]+)">/) || [])[1];
  check(Boolean(writeToken), 'the page carries a write token');
  const post = (body, headers = {'X-P2A-Write-Token': writeToken}) =>
    fetch(`${viewer}api/sessions/rgbd/prompts`, {
      method: 'POST', body, headers: Object.assign({'Content-Type': 'application/json'}, headers)});
  const unsigned = await post(JSON.stringify({prompt: spoon}), {});
  check(unsigned.status === 403, `a write without the page's token is 403 (${(await unsigned.json()).message})`);
  const bad = await post('{"prompt": 3');
  check(bad.status === 400, `a body that is not JSON is 400 (${(await bad.json()).message})`);
  const empty = await post(JSON.stringify({prompt: ''}));
  check(empty.status === 400, `an empty prompt is 400 (${(await empty.json()).message})`);
  const other = await post(JSON.stringify({session_id: 'two-prompts', prompt: spoon}));
  check(other.status === 400, `a body naming another session is 400 (${(await other.json()).message})`);
  const single = await fetch(`${viewer}api/sessions/single-view/cloud.ply`);
  check(single.status === 409, `a single-view session has no cloud: 409 (${(await single.json()).message})`);
  const after = await fetch(`${viewer}api/sessions/rgbd?after=x`);
  check(after.status === 400, `a bad ?after= is 400 (${(await after.json()).message})`);
  const frame = await fetch(`${viewer}api/sessions/rgbd/frames/99.jpg`);
  check(frame.status === 404, `a frame that is not there is 404 (${(await frame.json()).message})`);
}

// GET over HTTPS trusting `ca` (a self-signed certificate): {status, body}.
function httpsGet(url, ca, headers = {}) {
  return new Promise((resolve, reject) => {
    https.get(url, {ca, headers}, (response) => {
      let body = '';
      response.on('data', (c) => { body += c; });
      response.on('end', () => resolve({status: response.statusCode, body}));
    }).on('error', reject);
  });
}

// With --tokens the page and its endpoints ask for a robot's token, as the gRPC API does; with
// --tls-cert the viewer serves HTTPS with the gRPC port's certificate.
async function checkTokens(proxyPort) {
  log('a server with --tokens and --tls-cert');
  const token = 'viewer-test-token-0123456789abcdef';
  const tokens = path.join(out, 'tokens.txt');
  fs.writeFileSync(tokens, `robot-1 ${token}\n`);
  const cert = path.join(out, 'cert.pem'), key = path.join(out, 'key.pem');
  execFileSync('openssl', ['req', '-x509', '-newkey', 'ec', '-pkeyopt', 'ec_paramgen_curve:P-256',
                           '-nodes', '-days', '1', '-subj', '/CN=localhost', '-addext',
                           'subjectAltName=DNS:localhost,IP:127.0.0.1', '-keyout', key, '-out',
                           cert], {stdio: 'ignore'});
  const server = await startProcess(
      'server-tokens', ['p2a-server', '--listen', '127.0.0.1:0', '--pointing-proxy',
                        `127.0.0.1:${proxyPort}`, '--viewer-listen', '127.0.0.1:0', '--tokens',
                        tokens, '--tls-cert', cert, '--tls-key', key],
      /viewer on (https:\/\/\S+\/)/);
  const viewer = server[1].replace(/\/\/[^/:]+:/, '//127.0.0.1:');
  const ca = fs.readFileSync(cert);
  const none = await httpsGet(`${viewer}api/sessions`, ca);
  check(none.status === 401 && JSON.parse(none.body).status === 'UNAUTHENTICATED',
        `HTTPS, no token: 401 UNAUTHENTICATED (${JSON.parse(none.body).message})`);
  const wrong = await httpsGet(`${viewer}api/sessions`, ca,
                               {Authorization: 'Bearer not-a-token-of-this-server'});
  check(wrong.status === 401, 'a wrong token: 401');
  const bearer = await httpsGet(`${viewer}api/sessions`, ca, {Authorization: `Bearer ${token}`});
  check(bearer.status === 200 && Array.isArray(JSON.parse(bearer.body).sessions),
        'the robot\'s token as a bearer header: 200');
  const query = await httpsGet(`${viewer}api/sessions?token=${token}`, ca);
  check(query.status === 200, 'the token as ?token=: 200');
  const page = await httpsGet(viewer, ca);
  check(page.status === 401 && page.body.includes('name="token"'),
        'the page without a token: 401 and a form that asks for it');
  const opened = await httpsGet(`${viewer}?token=${token}`, ca);
  check(opened.status === 200 && opened.body.includes('viewer.js'), 'the page with ?token=: 200');
}

try {
  await main();
} catch (e) {
  ++failures;
  log(`FAILED: ${e.stack || e}`);
}
stopAll();
log(failures === 0 ? 'all checks passed' : `${failures} check(s) failed`);
process.exit(failures === 0 ? 0 : 1);
