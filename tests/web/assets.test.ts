import { createHash, randomBytes } from 'node:crypto';
import { readFileSync } from 'node:fs';
import { createServer, type Server } from 'node:http';
import type { AddressInfo } from 'node:net';
import { join } from 'node:path';
import { afterAll, beforeAll, describe, expect, it } from 'vitest';
import { AssetError, loadAsset, sha256Hex, verifyAsset, type AssetSpec } from '../../web/src/assets';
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
