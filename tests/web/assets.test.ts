import { createHash, randomBytes } from 'node:crypto';
import { readFileSync } from 'node:fs';
import { createServer, type Server } from 'node:http';
import type { AddressInfo } from 'node:net';
import { join } from 'node:path';
import { afterAll, beforeAll, describe, expect, it } from 'vitest';
import { AssetError, loadAsset, sha256Hex, verifyAsset, type AssetSpec, type AssetStage } from '../../web/src/assets';
import { validateManifest } from '../../web/src/manifest';
import { MODELS_DIR, modelsPresent, readJson } from './helpers/files';

/** The real decoder when the export exists (the smallest model), else random bytes: the check is the same. */
function sampleFile(): { spec: AssetSpec; bytes: Uint8Array } {
  if (modelsPresent()) {
    const spec = validateManifest(readJson(join(MODELS_DIR, 'manifest.json'))).models.decoder;
    return { spec, bytes: new Uint8Array(readFileSync(join(MODELS_DIR, spec.file))) };
  }
  const bytes = new Uint8Array(randomBytes(4096));
  return { spec: { file: 'decoder.onnx', bytes: bytes.length, sha256: createHash('sha256').update(bytes).digest('hex') }, bytes };
}

async function fault(promise: Promise<unknown>): Promise<AssetError> {
  const error = await promise.then(() => null, (e: unknown) => e);
  expect(error).toBeInstanceOf(AssetError);
  return error as AssetError;
}

describe('sha256 check', () => {
  const { spec, bytes } = sampleFile();

  it(`agrees with node:crypto and accepts the file the manifest describes (${modelsPresent() ? spec.file : 'random bytes: public/models absent'})`, async () => {
    expect(await sha256Hex(bytes)).toBe(createHash('sha256').update(bytes).digest('hex'));
    await expect(verifyAsset(spec, bytes)).resolves.toBeUndefined();
  });

  it('detects one changed byte and names the file', async () => {
    const changed = Uint8Array.from(bytes);
    changed[changed.length >> 1] ^= 0x01;
    const error = await fault(verifyAsset(spec, changed));
    expect(error.fault).toBe('checksum');
    expect(error.message).toMatch(new RegExp(`^${spec.file}: sha256 [0-9a-f]{64} does not match`));
  });

  it('reports a truncated file by its size before hashing', async () => {
    const error = await fault(verifyAsset(spec, bytes.subarray(0, bytes.length - 100)));
    expect(error.fault).toBe('truncated');
    expect(error.message).toBe(`${spec.file}: truncated: ${bytes.length - 100} of ${spec.bytes} bytes (re-download or re-export it)`);
  });
});

describe('loadAsset over HTTP', () => {
  const { spec, bytes } = sampleFile();
  const tampered = Uint8Array.from(bytes);
  tampered[0] ^= 0xff;
  const routes: Record<string, Uint8Array> = {
    '/good/decoder.onnx': bytes,
    '/short/decoder.onnx': bytes.subarray(0, bytes.length >> 1),
    '/tampered/decoder.onnx': tampered,
  };
  let server: Server;
  let base = '';

  beforeAll(async () => {
    server = createServer((request, response) => {
      const body = routes[(request.url ?? '').replace(/\?.*$/, '').replace(spec.file, 'decoder.onnx')];
      if (!body) return void response.writeHead(404).end();
      response.writeHead(200, { 'Content-Type': 'application/octet-stream' }).end(body);
    });
    await new Promise<void>((resolve) => server.listen(0, '127.0.0.1', resolve));
    base = `http://127.0.0.1:${(server.address() as AddressInfo).port}`;
  });
  afterAll(() => new Promise<void>((resolve) => server.close(() => resolve())));

  it('loads a good file', async () => {
    const asset = await loadAsset(`${base}/good/`, spec, null);
    expect(asset.fromCache).toBe(false);
    expect(asset.bytes).toEqual(bytes);
  });

  it.each([
    ['missing', '/missing/', 'missing', /not found at .*\(HTTP 404\)/],
    ['truncated', '/short/', 'truncated', /truncated: \d+ of \d+ bytes/],
    ['tampered', '/tampered/', 'checksum', /does not match the manifest's/],
  ])('rejects a %s file with a message naming it', async (_name, path, expectedFault, pattern) => {
    const error = await fault(loadAsset(`${base}${path}`, spec, null));
    expect(error.fault).toBe(expectedFault);
    expect(error.file).toBe(spec.file);
    expect(error.message.startsWith(`${spec.file}: `)).toBe(true);
    expect(error.message).toMatch(pattern);
  });
});

describe('loadAsset on a stalling server', () => {
  const { spec, bytes } = sampleFile();
  const half = bytes.length >> 1;
  const policy = { stallMs: 300, attempts: 3 };
  /** Per path: the Range header of each request, in order. */
  const seen = new Map<string, (string | undefined)[]>();
  const open: import('node:http').ServerResponse[] = [];
  let server: Server;
  let base = '';

  beforeAll(async () => {
    server = createServer((request, response) => {
      const path = (request.url ?? '').replace(/\?.*$/, '').replace(spec.file, 'decoder.onnx');
      const tries = seen.get(path) ?? [];
      tries.push(request.headers.range);
      seen.set(path, tries);
      const stall = () => void open.push(response); // headers and half the body, then silence
      if (path === '/resume/decoder.onnx' && tries.length === 1) {
        response.writeHead(200, { 'Content-Length': bytes.length }).write(bytes.subarray(0, half), stall);
      } else if (path === '/resume/decoder.onnx') {
        const from = Number(/bytes=(\d+)-/.exec(request.headers.range ?? '')?.[1] ?? 0);
        response.writeHead(206, { 'Content-Range': `bytes ${from}-${bytes.length - 1}/${bytes.length}` }).end(bytes.subarray(from));
      } else if (path === '/norange/decoder.onnx' && tries.length === 1) {
        response.writeHead(200, { 'Content-Length': bytes.length }).write(bytes.subarray(0, half), stall);
      } else if (path === '/norange/decoder.onnx') {
        response.writeHead(200).end(bytes);
      } else if (path === '/dead/decoder.onnx') {
        stall(); // not even headers
      } else response.writeHead(404).end();
    });
    await new Promise<void>((resolve) => server.listen(0, '127.0.0.1', resolve));
    base = `http://127.0.0.1:${(server.address() as AddressInfo).port}`;
  });
  afterAll(async () => {
    for (const response of open) response.destroy();
    await new Promise<void>((resolve) => server.close(() => resolve()));
  });

  it('aborts a stalled download and resumes it with a Range request for the missing bytes', async () => {
    const stages: [AssetStage, string | undefined][] = [];
    const asset = await loadAsset(`${base}/resume/`, spec, null, { policy, onStage: (_f, stage, note) => void stages.push([stage, note]) });
    expect(asset.bytes).toEqual(bytes);
    expect(seen.get('/resume/decoder.onnx')).toEqual([undefined, `bytes=${half}-`]);
    expect(stages).toEqual([['retrying', 'try 2 of 3 (no data for 0.3 s)'], ['checking', undefined]]);
  });

  it('starts over when the server ignores the Range request', async () => {
    const asset = await loadAsset(`${base}/norange/`, spec, null, { policy });
    expect(asset.bytes).toEqual(bytes);
    expect(seen.get('/norange/decoder.onnx')).toEqual([undefined, `bytes=${half}-`]);
  });

  it('reports a file that stalls on every try, naming it, the tries and what to do', async () => {
    const started = performance.now();
    const error = await fault(loadAsset(`${base}/dead/`, spec, null, { policy }));
    expect(performance.now() - started).toBeGreaterThanOrEqual(3 * policy.stallMs - 50);
    expect(seen.get('/dead/decoder.onnx')).toHaveLength(3);
    expect(error.fault).toBe('stalled');
    expect(error.message).toBe(
      `${spec.file}: download failed after 3 tries (no data for 0.3 s; 0.0 of ${(spec.bytes / 1e6).toFixed(1)} MB received): check the connection, then press Retry`,
    );
  });
});
