// Contract test: openapi.yaml lints clean, and the real posedb server's responses validate
// against the schemas it declares for each operation and status.
// Usage: POSEDB_BINARY=build/server/posedb node tests/contract/openapi.test.mjs
import { spawn, spawnSync } from 'node:child_process';
import { mkdtempSync, readFileSync, rmSync } from 'node:fs';
import { tmpdir } from 'node:os';
import { join, dirname } from 'node:path';
import { fileURLToPath } from 'node:url';
import assert from 'node:assert/strict';
import { test, after } from 'node:test';
import yaml from 'js-yaml';
import Ajv2020 from 'ajv/dist/2020.js';
import addFormats from 'ajv-formats';

const here = dirname(fileURLToPath(import.meta.url));
const root = join(here, '..', '..');
const binary = process.env.POSEDB_BINARY ?? join(root, 'build', 'server', 'posedb');
const specText = readFileSync(join(root, 'openapi.yaml'), 'utf8');
const spec = yaml.load(specText);

const ajv = new Ajv2020({ strict: false, allErrors: true });
addFormats(ajv);
ajv.addSchema({ ...spec, $id: 'openapi' });

// The JSON schema of `method path` answering `status`.
function responseSchema(path, method, status) {
  const operation = spec.paths[path]?.[method];
  assert.ok(operation, `openapi.yaml has no ${method} ${path}`);
  let response = operation.responses[String(status)];
  assert.ok(response, `openapi.yaml declares no ${status} for ${method} ${path}`);
  if (response.$ref) response = spec.components.responses[response.$ref.split('/').pop()];
  const [type, media] = Object.entries(response.content ?? {})[0] ?? [];
  return { type, schema: media?.schema };
}

function validate(path, method, res, body) {
  const { type, schema } = responseSchema(path, method, res.status);
  if (!schema) return;
  assert.equal(res.headers.get('content-type').split(';')[0], type, `${method} ${path}`);
  const check = ajv.compile({ $ref: 'openapi#' + pointer(schema) });
  assert.ok(check(body), `${method} ${path} ${res.status}: ${ajv.errorsText(check.errors)}\n${JSON.stringify(body).slice(0, 400)}`);
}

// A JSON pointer to `schema` inside the spec (inline schemas are found by identity).
function pointer(schema) {
  const seen = new Map();
  const walk = (node, at) => {
    if (node && typeof node === 'object') {
      seen.set(node, at);
      for (const [key, value] of Object.entries(node)) {
        walk(value, `${at}/${String(key).replaceAll('~', '~0').replaceAll('/', '~1')}`);
      }
    }
  };
  walk(spec, '');
  if (schema.$ref) return schema.$ref.slice(1);
  return seen.get(schema);
}

let server;
let base;
const dir = mkdtempSync(join(tmpdir(), 'posedb-contract-'));

async function startServer() {
  // The landing estimate stops at 1,000 drops, never by the clock (quick, deterministic).
  server = spawn(binary, ['serve', '--db', join(dir, 'db.sqlite'), '--port', '0',
    '--estimate-budget-s', '0', '--estimate-max-drops', '1000'], {
    stdio: ['ignore', 'pipe', 'ignore'],
  });
  const line = await new Promise((resolve, reject) => {
    let text = '';
    const timer = setTimeout(() => reject(new Error('posedb serve did not start')), 20000);
    server.stdout.on('data', (chunk) => {
      text += chunk;
      if (text.includes('\n')) {
        clearTimeout(timer);
        resolve(text);
      }
    });
    server.on('exit', () => reject(new Error('posedb serve exited')));
  });
  base = `http://127.0.0.1:${line.trim().split(':').pop()}`;
}

after(() => {
  server?.kill('SIGTERM');
  rmSync(dir, { recursive: true, force: true });
});

// A binary STL box, 30 x 20 x 10 mm.
function boxStl() {
  const v = [[0, 0, 0], [30, 0, 0], [0, 20, 0], [30, 20, 0], [0, 0, 10], [30, 0, 10], [0, 20, 10], [30, 20, 10]];
  const faces = [[0, 2, 1], [1, 2, 3], [4, 5, 6], [5, 7, 6], [0, 1, 4], [1, 5, 4], [2, 6, 3], [3, 6, 7], [0, 4, 2], [2, 4, 6], [1, 3, 5], [3, 7, 5]];
  const buffer = Buffer.alloc(84 + 50 * faces.length);
  buffer.writeUInt32LE(faces.length, 80);
  faces.forEach((face, i) => {
    face.forEach((index, corner) => {
      v[index].forEach((c, k) => buffer.writeFloatLE(c, 84 + 50 * i + 12 + 12 * corner + 4 * k));
    });
  });
  return buffer;
}

async function call(method, path, { body, query = '', template = path } = {}) {
  const res = await fetch(base + path + query, { method, body });
  const text = await res.text();
  const json = text && res.headers.get('content-type')?.includes('json') ? JSON.parse(text) : text;
  validate(template, method.toLowerCase(), res, json);
  return { res, json };
}

test('openapi.yaml lints clean with the recommended rules', () => {
  const redocly = join(here, 'node_modules', '.bin', 'redocly');
  const run = spawnSync(redocly, ['lint', join(root, 'openapi.yaml'), '--config', join(root, 'redocly.yaml')], {
    encoding: 'utf8',
  });
  assert.equal(run.status, 0, run.stdout + run.stderr);
  assert.match(run.stdout + run.stderr, /Your API description is valid/);
});

test('responses carry the fields openapi.yaml declares', async () => {
  await startServer();
  const served = await fetch(base + '/openapi.yaml').then((r) => r.text());
  assert.equal(served, specText, 'the server serves the same openapi.yaml');

  const upload = await call('POST', '/v1/models', { body: boxStl(), query: '?name=box' });
  assert.equal(upload.res.status, 202);
  const jobId = upload.json.job.id;
  const modelId = upload.json.model.id;
  let job;
  for (let i = 0; i < 600; ++i) {
    job = (await call('GET', `/v1/jobs/${jobId}`, { template: '/v1/jobs/{id}' })).json;
    if (['succeeded', 'failed', 'canceled'].includes(job.state)) break;
    await new Promise((r) => setTimeout(r, 50));
  }
  assert.equal(job.state, 'succeeded');
  const again = await call('POST', '/v1/models', { body: boxStl(), query: '?name=box' });
  assert.equal(again.res.status, 200);

  await call('GET', '/v1/models');
  const model = await call('GET', `/v1/models/${modelId}`, { template: '/v1/models/{id}' });
  assert.equal(model.json.status, 'ready');
  const poses = await call('GET', `/v1/models/${modelId}/poses`, { template: '/v1/models/{id}/poses' });
  assert.equal(poses.json.poses.length, 6);
  await call('GET', `/v1/models/${modelId}/poses/0`, { template: '/v1/models/{id}/poses/{index}' });
  await call('GET', '/v1/jobs');
  await call('GET', '/healthz');

  // A drop test: queued on the ready model, then its result, summary, CSV and landing map.
  const queued = await call('POST', `/v1/models/${modelId}/drops`, {
    body: JSON.stringify({ drops: 200, seed: 7 }),
    template: '/v1/models/{id}/drops',
  });
  assert.equal(queued.res.status, 202);
  let dropJob;
  for (let i = 0; i < 600; ++i) {
    dropJob = (await call('GET', `/v1/jobs/${queued.json.job.id}`, { template: '/v1/jobs/{id}' })).json;
    if (['succeeded', 'failed', 'canceled'].includes(dropJob.state)) break;
    await new Promise((r) => setTimeout(r, 50));
  }
  assert.equal(dropJob.state, 'succeeded');
  const dropId = dropJob.result.drop_id;
  const drop = await call('GET', `/v1/drops/${dropId}`, { template: '/v1/drops/{id}' });
  assert.equal(drop.json.drops, 200);
  assert.equal(drop.json.poses.length, 6);
  const listed = await call('GET', `/v1/models/${modelId}/drops`, { template: '/v1/models/{id}/drops' });
  assert.equal(listed.json.drops.length, 1);
  const csv = await call('GET', `/v1/drops/${dropId}.csv`, { template: '/v1/drops/{id}.csv' });
  assert.equal(csv.json.trim().split('\r\n').length, 1 + 6 + drop.json.unmatched.length);
  const landing = await call('GET', `/v1/drops/${dropId}/landing.png`, { template: '/v1/drops/{id}/landing.png' });
  assert.equal(landing.res.status, 200);
  const badDrop = await call('POST', `/v1/models/${modelId}/drops`, {
    body: JSON.stringify({ drops: 0 }),
    template: '/v1/models/{id}/drops',
  });
  assert.equal(badDrop.res.status, 400);
  assert.equal((await call('GET', '/v1/drops/d_nope', { template: '/v1/drops/{id}' })).res.status, 404);

  // Cameras and matching: the box lying flat, drawn as a 120 x 80 px dark rectangle (30 x 20 mm
  // at 0.25 mm/px) in a PGM frame.
  const camera = await fetch(base + '/v1/cameras', {
    method: 'POST',
    body: JSON.stringify({ id: 'cell-1', name: 'cell', mm_per_px: 0.25, origin_px: [320, 240] }),
  });
  validate('/v1/cameras', 'post', camera, await camera.json());
  assert.equal(camera.status, 201);
  await call('GET', '/v1/cameras');
  await call('GET', '/v1/cameras/cell-1', { template: '/v1/cameras/{camera_id}' });
  const pixels = Buffer.alloc(640 * 480, 200);
  for (let v = 200; v < 280; ++v) pixels.fill(50, v * 640 + 260, v * 640 + 380);
  const pgm = Buffer.concat([Buffer.from('P5\n640 480\n255\n'), pixels]);
  const matched = await call('POST', '/v1/match', { body: pgm, query: `?camera=cell-1&model=${modelId}` });
  assert.equal(matched.res.status, 200);
  assert.equal(matched.json.parts.length, 1);
  assert.equal(matched.json.parts[0].ambiguous, true, "a box's top and bottom look alike");
  await call('GET', `/v1/models/${modelId}/match-index`, { template: '/v1/models/{id}/match-index' });
  assert.equal((await call('POST', '/v1/match', { body: pgm, query: '?camera=nope' })).res.status, 404);
  assert.equal((await call('POST', '/v1/match', { body: 'no image', query: '?camera=cell-1' })).res.status, 422);
  const dropped = await call('DELETE', '/v1/cameras/cell-1', { template: '/v1/cameras/{camera_id}' });
  assert.equal(dropped.res.status, 204);

  // Problems.
  assert.equal((await call('GET', '/v1/models/m_nope', { template: '/v1/models/{id}' })).res.status, 404);
  assert.equal((await call('GET', '/v1/models', { query: '?limit=-1' })).res.status, 400);
  assert.equal((await call('POST', '/v1/models', { body: 'not a mesh at all' })).res.status, 415);
  assert.equal((await call('POST', '/v1/models', { body: '' })).res.status, 422);
  assert.equal((await call('GET', `/v1/jobs/j_nope`, { template: '/v1/jobs/{id}' })).res.status, 404);
  assert.equal((await call('DELETE', `/v1/jobs/${jobId}`, { template: '/v1/jobs/{id}' })).res.status, 409);
  const removed = await fetch(`${base}/v1/models/${modelId}`, { method: 'DELETE' });
  assert.equal(removed.status, 204);
});
