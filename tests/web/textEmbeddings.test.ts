/**
 * The manifest's precomputed text embeddings (written by Python, export/mlct_export/manifest.py)
 * replayed here: the shipped text encoder, run in Node through onnxruntime-web, must give the
 * table's embedding for every prompt in it, and the pipeline must take a table prompt from the
 * table and any other prompt from the encoder.
 */
import { readFileSync } from 'node:fs';
import { join } from 'node:path';
import { beforeAll, describe, expect, it } from 'vitest';
import { ManifestError, validateManifest, type Manifest } from '../../web/src/manifest';
import { encodeText, generateMotion, hasPrecomputed, type PipelineContext } from '../../web/src/pipeline';
import { initRuntime, type ModelSession } from '../../web/src/runtime/session';
import { decodeFloat32, precomputedTexts } from '../../web/src/textEmbeddings';
import { labelTableOf, understand } from '../../web/src/text/understanding';
import { PromptTokenizer } from '../../web/src/tokenizer';
import { MODELS_DIR, missingReason, modelsPresent, readJson } from './helpers/files';

/**
 * The table is onnxruntime's native x86 output; the int8 text encoder in WASM rounds its
 * dynamic quantisation differently (pipeline.test.ts INT8_TEXT: cosine >= 0.998). An fp32
 * encoder agrees to float32 rounding.
 */
const INT8_COSINE = 0.998;
const FP32_MAX_ABS = 1e-4;

describe('decodeFloat32', () => {
  it('reads little-endian float32 from base64', () => {
    const bytes = new Uint8Array(new Float32Array([1.5, -2, 3.25e-3]).buffer);
    const base64 = btoa(String.fromCharCode(...bytes));
    expect(Array.from(decodeFloat32(base64))).toEqual([1.5, -2, Math.fround(3.25e-3)]);
  });

  it('refuses a byte count that is not a whole number of floats', () => {
    expect(() => decodeFloat32(btoa('abcde'))).toThrow(/5 bytes is not a whole number of float32 values/);
  });
});

const have = modelsPresent();
const note = have ? '' : ` (skipped: ${missingReason('public/models/manifest.json')})`;

describe.skipIf(!have)(`precomputed text embeddings of the shipped manifest${note}`, () => {
  let manifest: Manifest;
  let ctx: PipelineContext;
  let sessions: Record<string, ModelSession>;

  beforeAll(async () => {
    manifest = validateManifest(readJson(join(MODELS_DIR, 'manifest.json')));
    const runtime = await initRuntime({ backend: 'wasm', threads: 1 });
    sessions = {};
    for (const key of ['text_encoder', 'cluster', 'denoiser', 'decoder'] as const) {
      const spec = manifest.models[key];
      sessions[key] = await runtime.createSession(spec.file, new Uint8Array(readFileSync(join(MODELS_DIR, spec.file))));
    }
    const tokenizer = new PromptTokenizer(
      readJson(join(MODELS_DIR, manifest.text.tokenizer)) as object,
      readJson(join(MODELS_DIR, manifest.text.tokenizer_config)) as object,
      manifest.text.max_tokens,
    );
    ctx = {
      manifest,
      tokenizer,
      models: { textEncoder: sessions.text_encoder!, cluster: sessions.cluster!, denoiser: sessions.denoiser!, decoder: sessions.decoder! },
      precomputed: precomputedTexts(manifest.text_embeddings),
      checkpoint: async () => undefined,
    };
  });

  it('holds the unconditional prompt and every example, for this text encoder', () => {
    const table = manifest.text_embeddings;
    expect(table, 'manifest.text_embeddings: run `mlct export --only embeddings`').toBeDefined();
    expect(table!.text_encoder_sha256).toBe(manifest.models.text_encoder.sha256);
    const prompts = new Set(table!.entries.map((e) => e.prompt));
    for (const prompt of [manifest.text.unconditional_prompt, ...manifest.examples]) expect(prompts.has(prompt.trim()), prompt).toBe(true);
  });

  it("matches the shipped encoder's own output for every prompt, token counts included", async () => {
    const int8 = manifest.models.text_encoder.precision === 'int8';
    for (const [prompt, entry] of ctx.precomputed!) {
      const encoded = await encodeText(ctx, prompt, false);
      expect(encoded.precomputed).toBe(false);
      expect(encoded.tokenCount, `"${prompt}" tokens`).toBe(entry.tokens);
      const ours = encoded.textEmbedding;
      expect(ours.length).toBe(manifest.text.embedding_dim);
      // the browser's own encoding and the table's are understood as the same (action, style)
      const labels = labelTableOf(manifest.understanding, manifest.text.embedding_dim);
      if (labels && encoded.understanding) expect(encoded.understanding.group, `"${prompt}" understood pair`).toBe(understand(entry.embedding, labels).group);
      if (int8) {
        const cosine = ours.reduce((dot, v, i) => dot + v * (entry.embedding[i] as number), 0);
        expect(cosine, `"${prompt}" cosine to the table`).toBeGreaterThanOrEqual(INT8_COSINE);
      } else {
        const worst = Math.max(...Array.from(ours, (v, i) => Math.abs(v - (entry.embedding[i] as number))));
        expect(worst, `"${prompt}" max abs error`).toBeLessThanOrEqual(FP32_MAX_ABS);
      }
    }
  });

  it('takes a table prompt from the table (no encoder, no tokenizer) and any other from the encoder', async () => {
    const example = manifest.examples[0] as string;
    expect(hasPrecomputed(ctx, `  ${example} `)).toBe(true);
    const noEncoder: PipelineContext = {
      ...ctx,
      tokenizer: null,
      models: { ...ctx.models, textEncoder: { ...sessions.text_encoder!, run: () => Promise.reject(new Error('the encoder ran')) } },
    };
    const params = { prompt: example, nfe: 2, omega: 4, seconds: 2, seed: 3 };
    const fromTable = await generateMotion(noEncoder, params, null);
    expect(fromTable.condition.precomputed).toBe(true);
    expect(fromTable.timings.textPrecomputed).toBe(true);
    expect(fromTable.timings.encodeMs).toBe(0);
    const tableEmbedding = ctx.precomputed!.get(example)!.embedding;
    expect(Array.from(fromTable.condition.textEmbedding)).toEqual(Array.from(tableEmbedding));
    // the denoiser gets the anchor of what the label table makes of the table's embedding
    const labels = labelTableOf(manifest.understanding, manifest.text.embedding_dim);
    if (labels) expect(Array.from(fromTable.condition.embedding)).toEqual(Array.from(understand(tableEmbedding, labels).conditioning));
    // The same controls give the same motion whatever ran before (a sweep leaves the encoder's encoding cached).
    const sweepLike = await generateMotion(ctx, params, null, false);
    expect(sweepLike.condition.precomputed).toBe(false);
    const again = await generateMotion(ctx, params, sweepLike.condition);
    expect(again.condition.precomputed).toBe(true);
    expect(Array.from(again.joints)).toEqual(Array.from(fromTable.joints));
    await expect(generateMotion(noEncoder, { ...params, prompt: 'a person jumps over a puddle' }, null)).rejects.toThrow(/tokenizer is still loading/);
  });

  it('refuses a table written for another text encoder, naming the command that rewrites it', () => {
    const json = readJson(join(MODELS_DIR, 'manifest.json')) as { text_embeddings: { text_encoder_sha256: string } };
    json.text_embeddings.text_encoder_sha256 = '0'.repeat(64);
    expect(() => validateManifest(json)).toThrow(ManifestError);
    expect(() => validateManifest(json)).toThrow(/text_embeddings was computed with another text encoder .*mlct export --only embeddings/);
  });
});
