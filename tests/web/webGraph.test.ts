/**
 * runtime/webGraph.ts: the external buffer of a model's web form, rebuilt from the model file
 * by the manifest's recipe. Python (export/mlct_export/web_graph.py) wrote the recipe and the
 * buffer's sha256; this replays it on the shipped files, and checks that the session built from a
 * web form gives its model file's outputs bit for bit.
 */
import { readFileSync } from 'node:fs';
import { join } from 'node:path';
import { describe, expect, it } from 'vitest';
import { sha256Hex } from '../../web/src/assets';
import { ManifestError, validateManifest, type ModelKey } from '../../web/src/manifest';
import { buildModelSession } from '../../web/src/runtime/modelSession';
import { initRuntime, type TensorData } from '../../web/src/runtime/session';
import { externalWeights, type WebGraphEntry } from '../../web/src/runtime/webGraph';
import { MODELS_DIR, missingReason, modelsPresent, readJson } from './helpers/files';

const entry = (tensors: WebGraphEntry['tensors'], weightsBytes: number): WebGraphEntry => ({
  file: 'toy.web.onnx', bytes: 1, sha256: '0'.repeat(64), weights: 'toy.web.weights',
  weights_bytes: weightsBytes, weights_sha256: '0'.repeat(64), fixed_dimensions: {}, tensors,
});

/** A toy "int8 file": 4 padding bytes, int8 values [2, 2, 3] at 4, float32 scales [2, 1, 3] at 17 (unaligned). */
function toyFile(): { bytes: Uint8Array; q: number[]; s: number[] } {
  const q = [1, -2, 3, 4, -5, 6, 7, 8, -9, 10, 11, -128];
  const s = [0.5, 0.25, 2, 1 / 3, 0.1, 3];
  const bytes = new Uint8Array(17 + 24);
  bytes.set(Int8Array.from(q).map((v) => v & 0xff) as unknown as Uint8Array, 4);
  const view = new DataView(bytes.buffer);
  s.forEach((v, i) => view.setFloat32(17 + 4 * i, v, true));
  return { bytes, q, s };
}

describe('externalWeights', () => {
  it('dequantizes int8 values by broadcast scales in float32, and copies byte ranges', () => {
    const { bytes, q, s } = toyFile();
    const out = externalWeights(bytes, entry([
      { offset: 0, values: 4, shape: [2, 2, 3], scales: 17, scale_shape: [2, 1, 3] },
      { offset: 48, copy: [4, 5] },
    ], 64));
    const got = Array.from(new Float32Array(out.buffer, 0, 12));
    const want = q.map((v, i) => Math.fround(v * Math.fround(s[Math.floor(i / 6) * 3 + (i % 3)] as number)));
    expect(got).toEqual(want);
    expect(Array.from(out.subarray(48, 53))).toEqual(Array.from(bytes.subarray(4, 9)));
    expect(Array.from(out.subarray(53))).toEqual(new Array(11).fill(0));
  });

  it('broadcasts a scalar scale and a per-column one', () => {
    const { bytes, q, s } = toyFile();
    const scalar = externalWeights(bytes, entry([{ offset: 0, values: 4, shape: [12], scales: 17, scale_shape: [1] }], 48));
    expect(Array.from(new Float32Array(scalar.buffer))).toEqual(q.map((v) => Math.fround(v * Math.fround(s[0] as number))));
    const columns = externalWeights(bytes, entry([{ offset: 0, values: 4, shape: [4, 3], scales: 17, scale_shape: [1, 3] }], 48));
    expect(Array.from(new Float32Array(columns.buffer))).toEqual(q.map((v, i) => Math.fround(v * Math.fround(s[i % 3] as number))));
  });

  it('names the tensor and the fix when a recipe reads outside the file or does not broadcast', () => {
    const { bytes } = toyFile();
    expect(() => externalWeights(bytes, entry([{ offset: 0, copy: [30, 20] }], 32))).toThrow(
      'toy.web.onnx: tensor 0 of its recipe reads bytes outside the model file (30 + 20 of 41 bytes); re-export the models',
    );
    expect(() => externalWeights(bytes, entry([{ offset: 0, values: 4, shape: [2, 6], scales: 17, scale_shape: [2, 3] }], 48))).toThrow(
      'toy.web.onnx: tensor 0 of its recipe has scales of shape [2, 3] that do not broadcast to [2, 6]; re-export the models',
    );
    expect(() => externalWeights(bytes, entry([{ offset: 8, copy: [0, 4] }], 8))).toThrow('tensor 0 of its recipe writes outside the external buffer');
  });
});

describe('manifest web_graph', () => {
  it('lists every bad field of a damaged entry', () => {
    const manifest = readJson(join(MODELS_DIR, 'manifest.json')) as { models: { denoiser: Record<string, unknown> } };
    const graph = manifest.models.denoiser.web_graph as Record<string, unknown> | undefined;
    if (!graph) return;
    manifest.models.denoiser.web_graph = { ...graph, sha256: 'nope', tensors: [{ offset: -1, copy: [1] }] };
    let error: unknown;
    try {
      validateManifest(manifest as never);
    } catch (e) {
      error = e;
    }
    expect(error).toBeInstanceOf(ManifestError);
    const message = (error as Error).message;
    expect(message).toContain('models.denoiser.web_graph.sha256 must be 64 lower-case hex digits, got "nope"');
    expect(message).toContain('models.denoiser.web_graph.tensors[0].offset must be >= 0, got -1');
    expect(message).toContain('models.denoiser.web_graph.tensors[0].copy must have 2 entries, got 1');
  });
});

const have = modelsPresent();
describe.skipIf(!have)(`the shipped web graphs${have ? '' : ` (skipped: ${missingReason('public/models/manifest.json')})`}`, () => {
  const manifest = have ? validateManifest(readJson(join(MODELS_DIR, 'manifest.json'))) : null;
  const withGraph = manifest ? (Object.entries(manifest.models).filter(([, m]) => m.web_graph) as [string, (typeof manifest.models)['denoiser']][]) : [];

  it('the text encoder, the denoiser and the decoder have one', () => {
    expect(withGraph.map(([key]) => key).sort()).toEqual(['decoder', 'denoiser', 'text_encoder']);
  });

  it('rebuild the buffer whose sha256 Python wrote', async () => {
    for (const [, spec] of withGraph) {
      const weights = externalWeights(new Uint8Array(readFileSync(join(MODELS_DIR, spec.file))), spec.web_graph!);
      expect(await sha256Hex(weights), spec.file).toBe(spec.web_graph!.weights_sha256);
    }
  });

  const wave = (n: number, k: number) => Float32Array.from({ length: n }, (_, i) => Math.sin(i * k));
  const ids = BigInt64Array.from([101n, 1037n, 2711n, 10457n, 1996n, 2157n, 2192n, 102n, 101n, 1037n, 2711n, 7365n, 102n, 0n, 0n, 0n]);
  /** Inputs per model: the text encoder gets a batch of two (its batch stays free), the decoder two lengths. */
  const feedsOf: Record<string, Record<string, TensorData>[]> = {
    text_encoder: [{ input_ids: { data: ids, dims: [2, 8] }, attention_mask: { data: ids.map((v) => (v > 0n ? 1n : 0n)), dims: [2, 8] } }],
    denoiser: ([[999, 3], [500, 1.5], [20, 0]] as const).map(([t, omega]) => ({
      sample: { data: wave(512, 0.37), dims: [1, 4, 128] },
      timestep: { data: Float32Array.of(t), dims: [1] },
      embedding: { data: wave(384, 0.11), dims: [1, 384] },
      omega: { data: Float32Array.of(omega), dims: [1] },
      reference: { data: wave(512, 0.05), dims: [1, 4, 128] },
    })),
    decoder: [40n, 196n].map((length) => ({ latent: { data: wave(512, 0.21), dims: [1, 4, 128] }, length: { data: BigInt64Array.of(length), dims: [1] } })),
  };

  it('give the outputs of their model files built with "all" bit for bit (onnxruntime-web, WASM)', async () => {
    const runtime = await initRuntime({ backend: 'wasm', threads: 1 });
    for (const [key, spec] of withGraph) {
      const bytes = new Uint8Array(readFileSync(join(MODELS_DIR, spec.file)));
      const graph = new Uint8Array(readFileSync(join(MODELS_DIR, spec.web_graph!.file)));
      const web = await buildModelSession(runtime, key as ModelKey, spec, bytes, graph);
      const plain = await runtime.createSession(spec.file, bytes, spec.web_graph!.fixed_dimensions, 'all');
      for (const [i, feeds] of (feedsOf[key] ?? []).entries()) {
        const [a, b] = [await web.run(feeds), await plain.run(feeds)];
        const name = web.outputNames[0] as string;
        expect(Array.from(a[name]!), `${key} case ${i}`).toEqual(Array.from(b[name]!));
      }
      await web.release();
      await plain.release();
    }
  });
});
