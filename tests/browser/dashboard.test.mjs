// Browser tests of the dashboard (web/index.html, served at GET /): headless Chromium, driven
// by playwright-core, against the real posedb server on a free port with a temporary database
// and a real uploaded part. Screenshots go to tests/browser/artifacts/ (git-ignored); with
// POSEDB_UPDATE_DOCS=1 the README's two are copied to docs/.
// Usage: POSEDB_BINARY=build/server/posedb node --test tests/browser/dashboard.test.mjs
import { spawn, spawnSync } from 'node:child_process';
import { copyFileSync, existsSync, mkdirSync, mkdtempSync, openSync, readFileSync, rmSync } from 'node:fs';
import { tmpdir } from 'node:os';
import { deflateSync } from 'node:zlib';
import { dirname, join } from 'node:path';
import { fileURLToPath } from 'node:url';
import assert from 'node:assert/strict';
import { after, before, test } from 'node:test';
import { chromium } from 'playwright-core';

const here = dirname(fileURLToPath(import.meta.url));
const root = join(here, '..', '..');
const binary = process.env.POSEDB_BINARY ?? join(root, 'build', 'server', 'posedb');
const chromiumPath = process.env.POSEDB_CHROMIUM ?? '/usr/bin/chromium';
const artifacts = process.env.POSEDB_BROWSER_ARTIFACTS ?? join(here, 'artifacts');
const lbracket = join(root, 'tests', 'data', 'lbracket.stl');
const scratch = mkdtempSync(join(tmpdir(), 'posedb-browser-'));
mkdirSync(artifacts, { recursive: true });

// The L bracket's poses (README: `posedb poses tests/data/lbracket.stl`).
const kLBracketPoses = 6;
const kLBracketVertices = 360;

const servers = [];
let browser;
let base;        // the server with workers
let queuedBase;  // a server with no workers: its jobs stay queued

const dbOf = (name) => join(scratch, `${name}.sqlite`);

async function startServer(name, workers, extra = []) {
  // The landing estimate stops at 1,000 drops, never by the clock (quick, deterministic).
  const args = ['serve', '--db', dbOf(name), '--port', '0', '--estimate-budget-s', '0',
    '--estimate-max-drops', '1000', ...extra];
  if (workers !== undefined) args.push('--workers', String(workers));
  const log = openSync(join(artifacts, `server-${name}.log`), 'w');
  const server = spawn(binary, args, { stdio: ['ignore', 'pipe', log] });
  servers.push(server);
  const line = await new Promise((resolve, reject) => {
    let text = '';
    const timer = setTimeout(() => reject(new Error(`${binary} serve did not start`)), 20000);
    server.stdout.on('data', (chunk) => {
      text += chunk;
      const match = /listening on [\d.]+:(\d+)/.exec(text);
      if (match) { clearTimeout(timer); resolve(match[1]); }
    });
    server.on('exit', (code) => reject(new Error(`${binary} serve exited with ${code}`)));
  });
  return `${extra.includes('--tls-cert') ? 'https' : 'http'}://127.0.0.1:${line}`;
}

before(async () => {
  assert.ok(existsSync(binary), `no posedb binary at ${binary} (set POSEDB_BINARY)`);
  assert.ok(existsSync(chromiumPath), `no Chromium at ${chromiumPath} (scripts/install-deps --test installs it)`);
  [base, queuedBase] = await Promise.all([startServer('main'), startServer('queued', 0)]);
  browser = await chromium.launch({
    executablePath: chromiumPath,
    headless: true,
    args: ['--no-sandbox', '--disable-gpu', '--disable-quic', '--no-first-run', '--disable-background-networking',
      '--disable-component-update', '--disable-sync', '--disable-dev-shm-usage'],
  });
});

after(async () => {
  await browser?.close();
  for (const server of servers) server.kill('SIGTERM');
  await Promise.all(servers.map((s) => new Promise((resolve) => (s.exitCode !== null ? resolve() : s.on('exit', resolve)))));
  rmSync(scratch, { recursive: true, force: true });
});

// A fresh page at 1280x800 that records console errors, page errors and failed requests.
async function openPage(url, { viewport = { width: 1280, height: 800 }, permissions = [], ignoreHTTPSErrors = false } = {}) {
  const context = await browser.newContext({ viewport, acceptDownloads: true, ignoreHTTPSErrors });
  if (permissions.length) await context.grantPermissions(permissions, { origin: new URL(url).origin });
  const page = await context.newPage();
  const problems = [];
  page.on('console', (m) => { if (m.type() === 'error') problems.push(`console: ${m.text()}`); });
  page.on('pageerror', (e) => problems.push(`page error: ${e.message}`));
  // Requests a navigation cuts short (net::ERR_ABORTED) are not failures of the page.
  page.on('requestfailed', (r) => {
    if (r.failure()?.errorText !== 'net::ERR_ABORTED') problems.push(`request failed: ${r.url()} ${r.failure()?.errorText}`);
  });
  await page.goto(url);
  return { page, context, problems };
}

function assertNoProblems(problems, allowed = []) {
  const left = problems.filter((p) => !allowed.some((a) => a.test(p)));
  assert.deepEqual(left, [], 'console errors, page errors or failed requests');
}

async function json(url, init) {
  const res = await fetch(url, init);
  assert.ok(res.ok, `${init?.method ?? 'GET'} ${url}: ${res.status}`);
  return res.status === 204 ? null : res.json();
}

async function openApiPaths(at) {
  const text = await (await fetch(`${at}/openapi.yaml`)).text();
  return new Set([...text.matchAll(/^ {2}['"]?(\/[^'":]*)['"]?:\s*$/gm)].map((m) => m[1]));
}

async function shot(page, name, options = {}) {
  const path = join(artifacts, name);
  await page.screenshot({ path, ...options });
  return path;
}

function toDocs(path, name) {
  if (process.env.POSEDB_UPDATE_DOCS === '1') copyFileSync(path, join(root, 'docs', name));
}

// Every <img> under `selector` has loaded with a real size.
async function imagesLoaded(page, selector) {
  await page.waitForFunction((sel) => {
    const images = [...document.querySelectorAll(sel)];
    return images.length > 0 && images.every((img) => img.complete && img.naturalWidth > 0);
  }, selector, { timeout: 30000 });
  return page.$$eval(selector, (images) => images.map((img) => img.naturalWidth));
}

let uploadedModelId;

// An 8-bit gray PNG of width x height from pixel(u, v) (0..255): signature, IHDR, one IDAT of
// unfiltered rows, IEND, each chunk with its CRC-32 (PNG spec, ISO/IEC 15948 sections 5 and 11).
const crcTable = Array.from({ length: 256 }, (_, n) => {
  let c = n;
  for (let k = 0; k < 8; k++) c = c & 1 ? 0xedb88320 ^ (c >>> 1) : c >>> 1;
  return c >>> 0;
});
function crc32(bytes) {
  let c = 0xffffffff;
  for (const b of bytes) c = crcTable[(c ^ b) & 0xff] ^ (c >>> 8);
  return (c ^ 0xffffffff) >>> 0;
}
function grayPng(width, height, pixel) {
  const chunk = (type, data) => {
    const head = Buffer.alloc(8);
    head.writeUInt32BE(data.length, 0);
    head.write(type, 4, 'latin1');
    const crc = Buffer.alloc(4);
    crc.writeUInt32BE(crc32(Buffer.concat([head.subarray(4), data])), 0);
    return Buffer.concat([head, data, crc]);
  };
  const ihdr = Buffer.alloc(13);
  ihdr.writeUInt32BE(width, 0);
  ihdr.writeUInt32BE(height, 4);
  ihdr.set([8, 0, 0, 0, 0], 8);  // 8-bit gray, deflate, no filter, no interlace
  const raw = Buffer.alloc((width + 1) * height);
  for (let v = 0; v < height; v++) {
    for (let u = 0; u < width; u++) raw[v * (width + 1) + 1 + u] = pixel(u, v);
  }
  return Buffer.concat([Buffer.from([0x89, 0x50, 0x4e, 0x47, 0x0d, 0x0a, 0x1a, 0x0a]),
    chunk('IHDR', ihdr), chunk('IDAT', deflateSync(raw)), chunk('IEND', Buffer.alloc(0))]);
}

// A chessboard of cols x rows inner corners (squares of `square` board units) seen through a
// mild perspective: pixel p shows board point H^-1 p, 4 x 4 samples per pixel, dark squares
// 40, light 215, a light margin around the board.
function chessboardPng({ cols, rows, width = 640, height = 480 }) {
  // Board (x, y in squares) to pixel: p ~ [[42, 4, 150], [-3, 40, 110], [0.0004, 0.0006, 1]] (x, y, 1).
  const H = [[42, 4, 150], [-3, 40, 110], [0.0004, 0.0006, 1]];
  const [a, b, c] = H[0]; const [d, e, f] = H[1]; const [g, hh, i] = H[2];
  const inv = [[e * i - f * hh, c * hh - b * i, b * f - c * e], [f * g - d * i, a * i - c * g, c * d - a * f],
    [d * hh - e * g, b * g - a * hh, a * e - b * d]];
  const n = 4;
  return grayPng(width, height, (u, v) => {
    let sum = 0;
    for (let sy = 0; sy < n; sy++) {
      for (let sx = 0; sx < n; sx++) {
        const pu = u + (sx + 0.5) / n; const pv = v + (sy + 0.5) / n;
        const w = inv[2][0] * pu + inv[2][1] * pv + inv[2][2];
        const x = (inv[0][0] * pu + inv[0][1] * pv + inv[0][2]) / w;
        const y = (inv[1][0] * pu + inv[1][1] * pv + inv[1][2]) / w;
        const inside = x >= 0 && y >= 0 && x < cols + 1 && y < rows + 1;
        sum += inside && (Math.floor(x) + Math.floor(y)) % 2 === 0 ? 40 : 215;
      }
    }
    return Math.round(sum / (n * n));
  });
}

test('upload with the file picker ends with the pose cards and their images loaded', async () => {
  const { page, context, problems } = await openPage(base + '/');
  // Job states the page shows, recorded from the moment the model page draws them.
  await page.evaluate(() => {
    window.seenJobStates = new Set();
    new MutationObserver(() => {
      for (const el of document.querySelectorAll('.job[data-state]')) window.seenJobStates.add(el.dataset.state);
    }).observe(document.body, { subtree: true, childList: true, attributes: true, attributeFilter: ['data-state'] });
  });
  await page.getByRole('heading', { name: 'Upload a part' }).waitFor();
  await page.setInputFiles('#upload-file', lbracket);
  await page.fill('#upload-name', 'L bracket');
  await page.selectOption('#upload-unit', 'mm');
  await page.getByText('Pose options').click();
  await page.fill('#opt-min_tilt_deg', '1');
  await page.getByRole('button', { name: 'Upload and compute poses' }).click();

  await page.waitForURL(/#\/models\/m_[A-Za-z0-9_]+$/);
  uploadedModelId = page.url().split('/').pop();
  await page.getByRole('heading', { name: 'L bracket', level: 1 }).waitFor();

  // The poses job's progress bar is on the page and ends at 100%.
  const bar = page.locator('.job [role="progressbar"]').first();
  await bar.waitFor();
  await page.waitForFunction(() => document.querySelectorAll('.pose').length > 0, null, { timeout: 60000 });
  await page.waitForFunction(() => document.querySelector('.job')?.dataset.state === 'succeeded', null, { timeout: 30000 });
  assert.equal(await bar.getAttribute('aria-valuenow'), '100');
  const states = await page.evaluate(() => [...window.seenJobStates]);
  assert.ok(states.includes('succeeded'), `job states shown: ${states}`);
  assert.ok(states.some((s) => s === 'queued' || s === 'running'), `the job was shown before it finished: ${states}`);

  assert.equal(await page.locator('.pose').count(), kLBracketPoses);
  const widths = await imagesLoaded(page, '.pose img');
  assert.equal(widths.length, kLBracketPoses);
  await imagesLoaded(page, 'figure img');
  assert.equal(await page.locator('figure img').count(), 2, 'overview and contact sheet');

  // The most probable pose first: by the landing estimate (1,000 drops on the test server) a
  // leg's flat face, with its interval beside the quasi-static 19.75 %, its tipping angle and
  // area (quasi-static, the slanted hull face came first, 23.1 %).
  const first = page.locator('.pose').first();
  assert.match(await first.locator('h3').innerText(), /^Pose 0$/);
  const text = await first.innerText();
  assert.match(text, /probability\s+\d+\.\d\d\s%\s\(95%\s\d+\.\d\s%\s–\s\d+\.\d\s%\)/);
  assert.match(text, /quasi-static\s+19\.75\s%/);
  assert.match(text, /tipping angle\s+40\.35°/);
  assert.match(text, /support area\s+285\.0\smm²/);

  // Mass properties and the mesh report.
  const part = await page.locator('section[aria-labelledby="facts-title"]').innerText();
  assert.match(part, /vertices\s+360/);
  assert.match(part, /watertight\s+yes/);
  assert.match(part, /volume\s+2352\.2\smm³/);
  assert.match(part, /No mesh warnings/);

  await page.waitForTimeout(300);
  const path = await shot(page, 'model-page.png', { fullPage: true });
  toDocs(path, 'dashboard-model.png');
  await shot(page, 'model-page-viewport.png');
  assertNoProblems(problems);
  await context.close();
});

test('a pose card copies its transform to the clipboard as JSON', async () => {
  assert.ok(uploadedModelId, 'needs the uploaded model');
  const { page, context, problems } = await openPage(`${base}/#/models/${uploadedModelId}`,
    { permissions: ['clipboard-read', 'clipboard-write'] });
  await imagesLoaded(page, '.pose img');
  await page.getByRole('button', { name: 'Copy the transform of pose 2 as JSON' }).click();
  await page.locator('#pose-2 .copied').getByText('Copied as JSON').waitFor();
  const copied = JSON.parse(await page.evaluate(() => navigator.clipboard.readText()));
  const pose = await json(`${base}/v1/models/${uploadedModelId}/poses/2`);
  assert.deepEqual(copied, pose.transform);
  // The picture kind switch swaps every card's image.
  await page.getByRole('button', { name: 'mask', exact: true }).click();
  await page.waitForFunction(() => [...document.querySelectorAll('.pose img')].every((i) => i.src.endsWith('kind=mask') && i.complete && i.naturalWidth > 0));
  assertNoProblems(problems);
  await context.close();
});

test('upload by drag and drop with a unit, then the models list and a confirmed delete', async () => {
  const { page, context, problems } = await openPage(base + '/');
  await page.getByRole('heading', { name: 'Upload a part' }).waitFor();
  // Drop the L bracket in centimetres: another model (same bytes, other options).
  const bytes = readFileSync(lbracket).toString('base64');
  const dataTransfer = await page.evaluateHandle((b64) => {
    const data = Uint8Array.from(atob(b64), (c) => c.charCodeAt(0));
    const transfer = new DataTransfer();
    transfer.items.add(new File([data], 'dropped-bracket.stl', { type: 'model/stl' }));
    return transfer;
  }, bytes);
  await page.dispatchEvent('.dropzone', 'dragover', { dataTransfer });
  await page.dispatchEvent('.dropzone', 'drop', { dataTransfer });
  await page.getByText('dropped-bracket.stl').waitFor();
  await page.selectOption('#upload-unit', 'cm');
  await page.getByRole('button', { name: 'Upload and compute poses' }).click();
  await page.waitForURL(/#\/models\/m_/);
  const droppedId = page.url().split('/').pop();
  assert.notEqual(droppedId, uploadedModelId);
  await page.waitForFunction(() => document.querySelectorAll('.pose').length > 0, null, { timeout: 60000 });
  const model = await json(`${base}/v1/models/${droppedId}`);
  assert.equal(model.unit, 'cm');
  assert.equal(model.name, 'dropped-bracket');

  // The list: name, status, vertex count, pose count, created.
  await page.getByRole('link', { name: 'Models', exact: true }).first().click();
  const row = page.locator(`tr[data-id="${droppedId}"]`);
  await row.getByText('ready').waitFor();
  const cells = await row.locator('td').allInnerTexts();
  assert.equal(cells[0], 'dropped-bracket');
  assert.equal(cells[2], String(kLBracketVertices));
  assert.equal(cells[3], String(kLBracketPoses));
  assert.match(cells[6], /\d\d:\d\d:\d\d/);
  await page.locator(`tr[data-id="${uploadedModelId}"]`).waitFor();
  await shot(page, 'home.png', { fullPage: true });

  // Delete asks first; Cancel keeps the model, Delete removes it.
  await row.getByRole('button', { name: 'Delete dropped-bracket' }).click();
  const dialog = page.getByRole('dialog');
  await dialog.getByText('Delete “dropped-bracket”?').waitFor();
  await shot(page, 'delete-confirm.png');
  await dialog.getByRole('button', { name: 'Cancel' }).click();
  assert.equal((await fetch(`${base}/v1/models/${droppedId}`)).status, 200);
  await row.getByRole('button', { name: 'Delete dropped-bracket' }).click();
  await dialog.getByRole('button', { name: 'Delete model' }).click();
  await row.waitFor({ state: 'detached' });
  assert.equal((await fetch(`${base}/v1/models/${droppedId}`)).status, 404);
  assertNoProblems(problems);
  await context.close();
});

test('a file posedb cannot read is answered in plain words', async () => {
  const { page, context, problems } = await openPage(base + '/');
  await page.setInputFiles('#upload-file', { name: 'broken.stl', mimeType: 'model/stl', buffer: Buffer.from('solid nothing\nendsolid\n') });
  await page.getByRole('button', { name: 'Upload and compute poses' }).click();
  const alert = page.locator('form [role="alert"]');
  await alert.waitFor();
  assert.match(await alert.innerText(), /^The file could not be used: .+|^posedb cannot read this kind of file/);
  // The server's 4xx answer is the only thing Chromium may log.
  assertNoProblems(problems, [/console: Failed to load resource: the server responded with a status of 4(15|22)/]);
  await context.close();
});

test('a queued job shows its progress bar and can be canceled', async () => {
  const { page, context, problems } = await openPage(queuedBase + '/');
  await page.setInputFiles('#upload-file', lbracket);
  await page.getByRole('button', { name: 'Upload and compute poses' }).click();
  await page.waitForURL(/#\/models\/m_/);
  const job = page.locator('.job').first();
  await job.waitFor();
  assert.equal(await job.getAttribute('data-state'), 'queued');
  const bar = job.getByRole('progressbar');
  assert.equal(await bar.getAttribute('aria-valuenow'), '0');
  assert.match(await page.locator('section[aria-labelledby="poses-title"]').innerText(), /Waiting for a worker/);
  await shot(page, 'queued-job.png');
  await job.getByRole('button', { name: /^Cancel job/ }).click();
  await page.waitForFunction(() => document.querySelector('.job')?.dataset.state === 'canceled');
  const jobs = await json(`${queuedBase}/v1/jobs`);
  assert.equal(jobs.jobs[0].state, 'canceled');
  // The home page lists it, canceled, with its model's name.
  await page.goto(queuedBase + '/');
  await page.locator('.job[data-state="canceled"]').getByRole('link', { name: 'lbracket' }).waitFor();
  assertNoProblems(problems);
  await context.close();
});

test('the drop test chart shows measured frequency against computed probability', async (t) => {
  assert.ok(uploadedModelId, 'needs the uploaded model');
  const paths = await openApiPaths(base);
  const { page, context, problems } = await openPage(`${base}/#/models/${uploadedModelId}`);
  await page.locator('#drops').waitFor();
  if (!paths.has('/v1/models/{id}/drops') || !paths.has('/v1/drops/{id}')) {
    await page.locator('#drops').getByText(/not available on this server yet/).waitFor();
    assertNoProblems(problems);
    await context.close();
    t.skip('drop tests: this server lists no /v1/models/{id}/drops and /v1/drops/{id} in openapi.yaml yet ' +
      '(the panel says "not available yet")');
    return;
  }
  await page.fill('#drop-drops', '400');
  await page.fill('#drop-seed', '7');
  await page.getByRole('button', { name: 'Run drop test' }).click();
  // The drop job's progress is shown, then the chart: one bar pair per computed pose, whiskers.
  await page.locator('#drops .job [role="progressbar"]').first().waitFor();
  await page.locator('#drops svg.chart').waitFor({ timeout: 240000 });
  const measured = await page.locator('#drops .bar-measured').count();
  assert.ok(measured >= kLBracketPoses, `measured bars: ${measured}`);
  assert.equal(await page.locator('#drops .bar-computed').count(), kLBracketPoses);
  assert.ok(await page.locator('#drops .whisker').count() >= kLBracketPoses);
  const stats = await page.locator('#drops .stats').innerText();
  assert.match(stats, /Type I/);
  assert.match(stats, /Type II/);
  if (paths.has('/v1/drops/{id}.csv')) {
    const href = await page.getByRole('link', { name: 'Download CSV' }).getAttribute('href');
    const csv = await (await fetch(base + href)).text();
    assert.match(csv, /^kind,pose_index/);
  }
  if ([...paths].some((p) => /^\/v1\/drops\/\{id\}\/.*landing.*\.png$/.test(p))) await imagesLoaded(page, '#drops img.landing');
  // The pose cards now carry the measured frequency too.
  assert.notEqual(await page.locator('#pose-0 .drop-freq').innerText(), 'not run');
  // The panel alone, with the sticky top bar out of its way.
  const path = join(artifacts, 'drops.png');
  await page.locator('#drops').screenshot({ path, style: '.top { position: static !important; }' });
  toDocs(path, 'dashboard-drops.png');
  assertNoProblems(problems);
  await context.close();
});

test('the match tester outlines a part on the frame', async (t) => {
  assert.ok(uploadedModelId, 'needs the uploaded model');
  const paths = await openApiPaths(base);
  if (!paths.has('/v1/match') || !paths.has('/v1/cameras')) {
    const { page, context, problems } = await openPage(`${base}/#/match`);
    await page.getByRole('heading', { name: 'Match tester' }).waitFor();
    await page.getByText(/Matching is not available on this server yet/).waitFor();
    await shot(page, 'match-unavailable.png');
    assertNoProblems(problems);
    await context.close();
    t.skip('matching: this server lists no /v1/cameras and /v1/match in openapi.yaml yet ' +
      '(the panel says "not available yet")');
    return;
  }
  // A frame at the render's scale: the shaded top view of pose 0, from a camera whose scale
  // is the render's.
  const pose = await json(`${base}/v1/models/${uploadedModelId}/poses/0`);
  const frame = Buffer.from(await (await fetch(base + pose.images.shaded)).arrayBuffer());
  const created = await json(`${base}/v1/cameras`, {
    method: 'POST', headers: { 'Content-Type': 'application/json' },
    body: JSON.stringify({ name: 'browser-test', mm_per_px: 1 / pose.render.px_per_mm, origin_px: pose.render.origin_px }),
  });
  const camera = created.camera ?? created;
  const { page, context, problems } = await openPage(`${base}/#/match`);
  await page.getByRole('heading', { name: 'Match tester' }).waitFor();
  await page.locator(`#match-camera option[value="${camera.id}"]`).waitFor({ state: 'attached' });
  await page.selectOption('#match-camera', camera.id);
  await page.setInputFiles('#match-file', { name: 'frame.png', mimeType: 'image/png', buffer: frame });
  await page.locator('.part-outline').first().waitFor({ state: 'attached', timeout: 30000 });
  // The model's outline through the camera, as the answer's outline_px.
  const points = await page.locator('.part-outline polygon.model-outline').first().getAttribute('points');
  assert.ok(points.trim().split(/\s+/).length >= 4, `outline polygon: ${points}`);
  const table = await page.getByRole('table', { name: 'Parts found' }).innerText();
  assert.match(table, /x, mm/);
  assert.match(await page.locator('.stats').innerText(), /round trip/);
  await shot(page, 'match.png', { fullPage: true });
  assertNoProblems(problems);
  await context.close();
});

test('the camera page calibrates from a chessboard and draws its corners and residuals', async (t) => {
  const paths = await openApiPaths(base);
  if (!paths.has('/v1/cameras') || !paths.has('/v1/cameras/{camera_id}/calibrate')) {
    t.skip('cameras: this server lists no /v1/cameras/{camera_id}/calibrate in openapi.yaml');
    return;
  }
  await json(`${base}/v1/cameras`, {
    method: 'POST', headers: { 'Content-Type': 'application/json' },
    body: JSON.stringify({ id: 'board-cam', name: 'board camera', mm_per_px: 0.5, origin_px: [320, 240] }),
  });
  const { page, context, problems } = await openPage(`${base}/#/cameras`);
  await page.getByRole('heading', { name: 'Cameras', exact: true }).waitFor();
  const list = page.getByRole('table', { name: 'Cameras' });
  await list.getByRole('link', { name: 'board camera' }).click();
  await page.getByRole('heading', { name: 'Camera model' }).waitFor();
  assert.match(await page.locator('section[aria-labelledby="camera-title"]').innerText(), /mm per px at the table\s+0\.5\s?mm/);

  // A 7 x 5 board through a mild perspective, calibrated through the page (a homography: the
  // camera has no lens yet).
  const cols = 7;
  const rows = 5;
  await page.fill('#cal-cols', String(cols));
  await page.fill('#cal-rows', String(rows));
  await page.fill('#cal-square', '20');
  await page.setInputFiles('#cal-file', { name: 'board.png', mimeType: 'image/png', buffer: chessboardPng({ cols, rows }) });
  await page.locator('.corner-marker').first().waitFor({ state: 'attached', timeout: 30000 });
  assert.equal(await page.locator('.corner-marker').count(), cols * rows);
  await imagesLoaded(page, '.corners-figure img');
  const camera = await json(`${base}/v1/cameras/board-cam`);
  const table = camera.calibration_report.table;
  assert.equal(table.corners_px.length, cols * rows);
  assert.equal(await page.locator('.fit-rms').innerText(), table.rms_px.toFixed(4));
  assert.match(await page.locator('.rms-px').innerText(), new RegExp(`^${table.rms_px.toFixed(4)}\\s?px$`));
  assert.equal(await page.locator('.histogram rect').count(), 10);
  assert.match(await page.getByRole('table', { name: 'Largest corner residuals' }).innerText(), /Residual, px/);
  // The list follows the calibration.
  await list.getByRole('cell', { name: 'homography' }).waitFor();
  await shot(page, 'camera.png', { fullPage: true });
  // The README's picture: the camera's model and report, and its corners.
  const top = await page.locator('section[aria-labelledby="camera-title"]').boundingBox();
  const bottom = await page.locator('section[aria-labelledby="corners-title"]').boundingBox();
  const clip = { x: 0, y: top.y - 8, width: 1280, height: bottom.y + bottom.height - top.y + 16 };
  toDocs(await shot(page, 'camera-calibrated.png', { fullPage: true, clip }), 'dashboard-camera.png');

  // Shown again later from the stored report, without the frame; and on a narrow window.
  await page.reload();
  await page.locator('.corner-marker').first().waitFor({ state: 'attached' });
  assert.equal(await page.locator('.corner-marker').count(), cols * rows);
  await page.setViewportSize({ width: 390, height: 844 });
  assert.ok(await page.evaluate(() => document.documentElement.scrollWidth - window.innerWidth) <= 0,
    'the camera page scrolls sideways at 390 px');
  await shot(page, 'camera-narrow.png', { fullPage: true });
  assertNoProblems(problems);
  await context.close();
});

test('works on a narrow window and from the keyboard', async () => {
  assert.ok(uploadedModelId, 'needs the uploaded model');
  const { page, context, problems } = await openPage(base + '/', { viewport: { width: 390, height: 844 } });
  await page.locator(`tr[data-id="${uploadedModelId}"]`).waitFor();
  const overflow = () => page.evaluate(() => document.documentElement.scrollWidth - window.innerWidth);
  assert.ok(await overflow() <= 0, 'the home page scrolls sideways at 390 px');

  // Every control has a name a screen reader can say; every field a label.
  const unnamed = await page.evaluate(() => [...document.querySelectorAll('button, a[href], input, select')].filter((el) => {
    if (el.matches('input, select')) return !(el.labels && el.labels.length) && !el.getAttribute('aria-label');
    return !(el.getAttribute('aria-label') || el.textContent.trim());
  }).map((el) => el.outerHTML.slice(0, 80)));
  assert.deepEqual(unnamed, []);

  // Tab reaches the file chooser, the upload button (once a file is chosen) and the rows' actions.
  await page.setInputFiles('#upload-file', lbracket);
  const reached = new Set();
  await page.locator('body').focus();
  for (let i = 0; i < 60; i++) {
    await page.keyboard.press('Tab');
    reached.add(await page.evaluate(() => {
      const el = document.activeElement;
      return el.id || el.getAttribute('aria-label') || el.textContent.trim().slice(0, 40);
    }));
  }
  for (const want of ['upload-file', 'upload-unit', 'Upload and compute poses', 'L bracket', 'Delete L bracket']) {
    assert.ok(reached.has(want), `Tab never reached ${want}: ${[...reached].join(' | ')}`);
  }
  // A visible focus ring.
  await page.locator('#upload-unit').focus();
  await page.keyboard.press('Shift+Tab');
  await page.keyboard.press('Tab');
  const outline = await page.evaluate(() => getComputedStyle(document.activeElement).outlineStyle);
  assert.notEqual(outline, 'none');

  // Enter on a model's link opens its page, which also fits.
  await page.getByRole('table', { name: 'Models' }).getByRole('link', { name: 'L bracket' }).focus();
  await page.keyboard.press('Enter');
  await imagesLoaded(page, '.pose img');
  assert.ok(await overflow() <= 0, 'the model page scrolls sideways at 390 px');
  await shot(page, 'model-narrow.png', { fullPage: true });
  assertNoProblems(problems);
  await context.close();
});

test('on a server with --auth on the page asks for an API key, then works with it', async () => {
  // Without auth (the other servers) nothing of this shows.
  {
    const { page, context, problems } = await openPage(base + '/');
    await page.getByRole('heading', { name: 'Models', exact: true }).waitFor();
    await page.waitForFunction(() => document.querySelector('#health .dot.ok'));
    assert.ok(await page.locator('#key-button').isHidden());
    assert.ok(await page.locator('#key-banner').isHidden());
    assert.equal(await page.evaluate(() => document.querySelector('#key-dialog').open), false);
    assertNoProblems(problems);
    await context.close();
  }

  // An engineer's key, made before the server starts; `keys add` prints it on its first line.
  const made = spawnSync(binary, ['keys', 'add', '--role', 'engineer', '--db', dbOf('auth'), '--name', 'browser test'],
    { encoding: 'utf8' });
  assert.equal(made.status, 0, made.stderr);
  const key = made.stdout.split('\n')[0].trim();
  assert.match(key, /^pdb_[0-9a-f]{40}$/);
  const authBase = await startServer('auth', undefined, ['--auth', 'on']);
  assert.equal((await fetch(`${authBase}/v1/models`)).status, 401, 'the server needs a key');

  const { page, context, problems } = await openPage(authBase + '/');
  const dialog = page.getByRole('dialog', { name: 'This server needs an API key' });
  await dialog.waitFor();
  const input = dialog.getByLabel('API key');
  assert.equal(await input.getAttribute('type'), 'password');
  assert.equal(await page.evaluate(() => document.activeElement.id), 'key-input');
  await shot(page, 'api-key-prompt.png');

  // A wrong key is refused in plain words, and not kept.
  await input.fill('pdb_' + '0'.repeat(40));
  await dialog.getByRole('button', { name: 'Save' }).click();
  await dialog.getByRole('alert').getByText(/did not accept this key/).waitFor();
  await shot(page, 'api-key-wrong.png');
  assert.equal((await context.cookies()).filter((c) => c.name === 'posedb_key').length, 0);

  // The right one: the dialog closes and the models view loads; from here on nothing fails.
  problems.length = 0;  // the 401s that asked for the key
  await input.fill(key);
  await dialog.getByRole('button', { name: 'Save' }).click();
  await dialog.waitFor({ state: 'hidden' });
  const cookie = (await context.cookies()).find((c) => c.name === 'posedb_key');
  assert.equal(cookie?.value, key);
  assert.equal(cookie.sameSite, 'Strict');
  await page.getByRole('heading', { name: 'Models', exact: true }).waitFor();
  await page.getByText('No models yet: upload a part above.').waitFor();
  assert.ok(await page.locator('#key-banner').isHidden());

  // An upload by the page (a POST with the cookie and the page's Origin) and its pictures.
  await page.setInputFiles('#upload-file', lbracket);
  await page.fill('#upload-name', 'L bracket');
  await page.getByRole('button', { name: 'Upload and compute poses' }).click();
  await page.waitForURL(/#\/models\/m_[A-Za-z0-9_]+$/);
  await page.waitForFunction(() => document.querySelectorAll('.pose').length > 0, null, { timeout: 60000 });
  const widths = await imagesLoaded(page, '.pose img');
  assert.equal(widths.length, kLBracketPoses);
  await imagesLoaded(page, 'figure img');
  // The mesh download link carries the key too.
  const [download] = await Promise.all([page.waitForEvent('download'), page.getByRole('link', { name: 'Download mesh' }).click()]);
  assert.equal(await download.failure(), null);
  assert.equal(readFileSync(await download.path()).length, readFileSync(lbracket).length);
  assertNoProblems(problems);

  // The header's "API key" button forgets the key: the page asks again, with a banner.
  await page.getByRole('button', { name: 'API key', exact: true }).click();
  const change = page.getByRole('dialog', { name: 'API key' });
  await change.getByRole('button', { name: 'Forget key' }).click();
  await change.waitFor({ state: 'hidden' });
  assert.equal((await context.cookies()).filter((c) => c.name === 'posedb_key').length, 0);
  await page.locator('#key-banner').getByText('This server needs an API key').waitFor();
  await context.close();
});

test('over HTTPS (--tls-cert) with --auth on, the key cookie is Secure and an upload works', async () => {
  // A throwaway self-signed certificate for 127.0.0.1, made with the openssl tool.
  const cert = join(scratch, 'tls-cert.pem');
  const key = join(scratch, 'tls-key.pem');
  const made = spawnSync('openssl', ['req', '-x509', '-newkey', 'ec', '-pkeyopt', 'ec_paramgen_curve:P-256', '-nodes',
    '-keyout', key, '-out', cert, '-days', '2', '-subj', '/CN=posedb browser test', '-addext', 'subjectAltName=IP:127.0.0.1'],
  { encoding: 'utf8' });
  assert.equal(made.status, 0, made.stderr);
  const keys = spawnSync(binary, ['keys', 'add', '--role', 'engineer', '--db', dbOf('tls'), '--name', 'browser over tls'],
    { encoding: 'utf8' });
  assert.equal(keys.status, 0, keys.stderr);
  const apiKey = keys.stdout.split('\n')[0].trim();
  const tlsBase = await startServer('tls', undefined, ['--auth', 'on', '--tls-cert', cert, '--tls-key', key]);
  assert.match(tlsBase, /^https:/);

  // The browser does not know the certificate's issuer; it is told to accept it.
  const { page, context, problems } = await openPage(tlsBase + '/', { ignoreHTTPSErrors: true });
  const dialog = page.getByRole('dialog', { name: 'This server needs an API key' });
  await dialog.waitFor();
  problems.length = 0;  // the 401s that asked for the key
  await dialog.getByLabel('API key').fill(apiKey);
  await dialog.getByRole('button', { name: 'Save' }).click();
  await dialog.waitFor({ state: 'hidden' });
  const cookie = (await context.cookies()).find((c) => c.name === 'posedb_key');
  assert.equal(cookie?.value, apiKey);
  assert.equal(cookie.secure, true, 'over https the key cookie is Secure');
  await page.waitForFunction(() => document.querySelector('#health .dot.ok'));
  await page.getByText('No models yet: upload a part above.').waitFor();

  await page.setInputFiles('#upload-file', lbracket);
  await page.fill('#upload-name', 'L bracket over TLS');
  await page.getByRole('button', { name: 'Upload and compute poses' }).click();
  await page.waitForURL(/#\/models\/m_[A-Za-z0-9_]+$/);
  await page.waitForFunction(() => document.querySelectorAll('.pose').length > 0, null, { timeout: 60000 });
  assert.equal((await imagesLoaded(page, '.pose img')).length, kLBracketPoses);
  assertNoProblems(problems);
  await shot(page, 'model-page-over-https.png');
  await context.close();
});
