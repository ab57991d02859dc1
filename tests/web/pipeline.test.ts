/**
 * The real exported ONNX models in Node through web/src/runtime/session.ts
 * (onnxruntime-web, WASM, one thread) and web/src/pipeline.ts, against the
 * final latent and joints that Python recorded in tests/vectors/sampler_trace.json.
 * Traces with "understood" ran cluster and denoiser on the label table's anchor for the
 * prompt (text/understanding.ts), as both pipelines do.
 */
import { readFileSync } from 'node:fs';
import { join } from 'node:path';
import { beforeAll, describe, expect, it } from 'vitest';
import { MODEL_KEYS, validateManifest, type Manifest } from '../../web/src/manifest';
import { verifyAsset } from '../../web/src/assets';
import { encodeText, encodeTexts, generateMotion, hasPrecomputed, type LoadedModels, type PipelineContext, type TextCondition } from '../../web/src/pipeline';
import { precomputedTexts } from '../../web/src/textEmbeddings';
import { buildModelSession } from '../../web/src/runtime/modelSession';
import { initRuntime, type ModelSession } from '../../web/src/runtime/session';
import { PromptTokenizer } from '../../web/src/tokenizer';
import { MODELS_DIR, missingReason, modelsPresent, readJson, vectorCases, vectorsPresent } from './helpers/files';

interface TraceCase {
  prompt: string;
  /** (384,) text encoder output recorded by Python (newer traces). */
  embedding?: number[];
  /** The label table chose the denoiser's embedding (conditioning; null understanding: the empty prompt). */
  understood?: boolean;
  understanding?: { actions: [string, number][]; style: [string, number]; group: number; own?: boolean } | null;
  /** (384,) what cluster and denoiser got: the anchor, or the embedding itself. */
  conditioning?: number[];
  nfe: number;
  omega: number;
  seed: number;
  latent: number[];
  joints: number[];
  frames: number;
}

/**
 * fp32 graphs (cluster, denoiser, decoder here) agree with Python's native CPU kernels
 * to float32 rounding. int8 graphs do not: onnxruntime's dynamic-quantisation kernels
 * differ between WASM and native x86 (measured: embedding cosine 0.99915 on one trace
 * prompt, 1.0 on the others), and the sampler carries that into the motion.
 */
const EXACT = { embedding: 1e-4, latent: 1e-4, jointsM: 1e-4 };
/** Text encoder int8: embedding cosine to Python's, and the end-to-end drift it causes (measured 4e-3 / 14 mm). */
const INT8_TEXT = { cosine: 0.998, latent: 1e-2, jointsM: 0.03 };
/**
 * Denoiser int8: WASM's and native x86's int8 MatMul round differently now and then, and the
 * sampler carries one flipped rounding into the latent (measured on the ct_cpu_v4_student export of
 * 2026-12-13: 1.6e-7 on three trace cases, 0.015 latent / 5.5 mm joints on the fourth, from the
 * same embedding).
 */
const INT8_DENOISER = { latent: 0.04, jointsM: 0.02 };

/** The tolerances of the models' precisions: fp32 agrees exactly, each int8 graph adds its drift. */
function toleranceOf(manifest: Manifest, textEncoder: boolean): { latent: number; jointsM: number } {
  const text = textEncoder && manifest.models.text_encoder.precision === 'int8' ? INT8_TEXT : EXACT;
  const denoiser = manifest.models.denoiser.precision === 'int8' ? INT8_DENOISER : EXACT;
  return { latent: Math.max(text.latent, denoiser.latent), jointsM: Math.max(text.jointsM, denoiser.jointsM) };
}

const have = modelsPresent() && vectorsPresent('sampler_trace.json');
const note = have ? '' : ` (skipped: ${missingReason(modelsPresent() ? 'tests/vectors/sampler_trace.json' : 'public/models/manifest.json')})`;

function maxAbsDiff(a: ArrayLike<number>, b: readonly number[]): number {
  expect(a.length).toBe(b.length);
  let worst = 0;
  for (let i = 0; i < b.length; i++) worst = Math.max(worst, Math.abs((a[i] as number) - (b[i] as number)));
  return worst;
}

describe.skipIf(!have)(`ONNX pipeline in Node (onnxruntime-web)${note}`, () => {
  let manifest: Manifest;
  let ctx: PipelineContext;

  beforeAll(async () => {
    manifest = validateManifest(readJson(join(MODELS_DIR, 'manifest.json')));
    const runtime = await initRuntime({ backend: 'wasm', threads: 1 });
    const sessions: Partial<Record<string, ModelSession>> = {};
    for (const key of MODEL_KEYS) {
      const spec = manifest.models[key];
      const bytes = new Uint8Array(readFileSync(join(MODELS_DIR, spec.file)));
      await verifyAsset(spec, bytes);
      const graph = spec.web_graph ? new Uint8Array(readFileSync(join(MODELS_DIR, spec.web_graph.file))) : null;
      if (spec.web_graph && graph) await verifyAsset(spec.web_graph, graph);
      // As the page builds them (web/src/runtime/modelSession.ts): the denoiser from its web form.
      sessions[key] = await buildModelSession(runtime, key, spec, bytes, graph);
    }
    const models: LoadedModels = {
      textEncoder: sessions.text_encoder!,
      cluster: sessions.cluster!,
      denoiser: sessions.denoiser!,
      decoder: sessions.decoder!,
    };
    const tokenizer = new PromptTokenizer(
      readJson(join(MODELS_DIR, manifest.text.tokenizer)) as object,
      readJson(join(MODELS_DIR, manifest.text.tokenizer_config)) as object,
      manifest.text.max_tokens,
    );
    ctx = { manifest, tokenizer, models, checkpoint: async () => undefined };
  });

  it('exposes the input and output names of docs/CONTRACT.md', () => {
    expect([...ctx.models.textEncoder.inputNames].sort()).toEqual(['attention_mask', 'input_ids']);
    expect([...ctx.models.cluster.outputNames]).toEqual(['reference']);
    expect([...ctx.models.denoiser.inputNames].sort()).toEqual(['embedding', 'omega', 'reference', 'sample', 'timestep']);
    expect([...ctx.models.decoder.outputNames]).toEqual(['joints']);
  });

  const paramsOf = (trace: TraceCase) => ({
    prompt: trace.prompt,
    nfe: trace.nfe,
    omega: trace.omega,
    seed: trace.seed,
    seconds: trace.frames / manifest.motion.fps,
  });
  const labelOf = (t: TraceCase) => `"${t.prompt}" nfe=${t.nfe} omega=${t.omega} seed=${t.seed}`;

  it("from Python's embedding, reproduces the trace's latent and joints (cluster, sampler, denoiser, decoder)", async () => {
    for (const trace of vectorCases<TraceCase>('sampler_trace.json')) {
      if (!trace.embedding) throw new Error('sampler_trace.json has no "embedding": re-run python -m mlct_export.make_vectors');
      const textEmbedding = Float32Array.from(trace.embedding);
      const embedding = trace.conditioning ? Float32Array.from(trace.conditioning) : textEmbedding;
      const { reference } = await ctx.models.cluster.run({ embedding: { data: embedding, dims: [1, embedding.length] } });
      const condition: TextCondition = {
        prompt: trace.prompt.trim(), unconditional: trace.prompt.trim() === '', tokenCount: 0, droppedTokens: 0,
        embedding, textEmbedding, understanding: null, reference: reference!, encodeMs: 0, clusterMs: 0, precomputed: false,
      };
      const motion = await generateMotion(ctx, paramsOf(trace), condition);
      const label = labelOf(trace);
      expect(motion.frames, `${label} frames`).toBe(trace.frames);
      expect(motion.timings.stepsMs, `${label} denoiser calls`).toHaveLength(trace.nfe);
      const tolerance = toleranceOf(manifest, false);
      expect(maxAbsDiff(motion.latent, trace.latent), `${label} latent max abs error`).toBeLessThanOrEqual(tolerance.latent);
      expect(maxAbsDiff(motion.joints, trace.joints), `${label} joints max abs error (m)`).toBeLessThanOrEqual(tolerance.jointsM);
    }
  });

  it('from the prompt, matches the trace end to end (text encoder and label table included)', async () => {
    const int8 = manifest.models.text_encoder.precision === 'int8';
    const cases = vectorCases<TraceCase>('sampler_trace.json');
    if (manifest.understanding) expect(cases.every((t) => t.understood), 'sampler_trace.json predates the label table: re-run python -m mlct_export.make_vectors').toBe(true);
    for (const trace of cases) {
      const label = labelOf(trace);
      const motion = await generateMotion(ctx, paramsOf(trace), null);
      if (trace.understood) {
        const seen = motion.condition.understanding;
        expect(seen?.group ?? null, `${label} understood pair`).toBe(trace.understanding?.group ?? null);
        expect(seen?.actions.map((a) => a.label) ?? null, `${label} nearest actions`).toEqual(trace.understanding?.actions.map(([a]) => a) ?? null);
        // an anchor is the table's own row: the same float32 values in both languages; a prompt worded
        // like the captions (own) runs on this encoder's own embedding, compared below
        if (trace.understanding?.own) {
          expect(seen?.own, `${label} own embedding`).toBe(true);
          expect(motion.condition.embedding, `${label} own embedding`).toEqual(motion.condition.textEmbedding);
        } else if (trace.understanding) expect(Array.from(motion.condition.embedding), `${label} conditioning`).toEqual(Array.from(Float32Array.from(trace.conditioning ?? [])));
        else expect(motion.condition.embedding, `${label} the empty prompt runs on its own embedding`).toBe(motion.condition.textEmbedding);
      }
      if (trace.embedding) {
        const e = motion.condition.textEmbedding;
        if (int8) expect(e.reduce((dot, v, i) => dot + v * (trace.embedding![i] as number), 0), `${label} embedding cosine`).toBeGreaterThanOrEqual(INT8_TEXT.cosine);
        else expect(maxAbsDiff(e, trace.embedding), `${label} embedding max abs error`).toBeLessThanOrEqual(EXACT.embedding);
      }
      const tolerance = toleranceOf(manifest, true);
      expect(maxAbsDiff(motion.latent, trace.latent), `${label} latent max abs error`).toBeLessThanOrEqual(tolerance.latent);
      expect(maxAbsDiff(motion.joints, trace.joints), `${label} joints max abs error (m)`).toBeLessThanOrEqual(tolerance.jointsM);
    }
  });

  it('reuses the cached text encoding when only the sliders change', async () => {
    const params = { prompt: 'a person walks', nfe: 1, omega: 2, seed: 3, seconds: 2 };
    const first = await generateMotion(ctx, params, null);
    const second = await generateMotion(ctx, { ...params, nfe: 2 }, first.condition);
    expect(first.timings.textCached).toBe(false);
    expect(second.timings.textCached).toBe(true);
    expect(second.condition.embedding).toBe(first.condition.embedding);
  });

  it('encodes several prompts in one call (padded) as it encodes each alone, table prompts from the table', async () => {
    const withTable: PipelineContext = { ...ctx, precomputed: precomputedTexts(manifest.text_embeddings) };
    const fromTable = manifest.examples[0] as string;
    const prompts = ['a boxer throws fast jabs with both fists while stepping forward', 'a person bows', fromTable, '', 'someone waves'];
    const batched = await encodeTexts(withTable, prompts);
    expect(batched.map((c) => c.prompt)).toEqual(prompts.map((p) => p.trim()));
    for (const [i, prompt] of prompts.entries()) {
      const alone = await encodeText(withTable, prompt);
      const got = batched[i] as TextCondition;
      expect(got.precomputed, prompt).toBe(hasPrecomputed(withTable, prompt));
      if (prompt === fromTable) expect(got.precomputed).toBe(true);
      expect(got.tokenCount, prompt).toBe(alone.tokenCount);
      expect(got.unconditional, prompt).toBe(prompt === '');
      expect(maxAbsDiff(got.textEmbedding, Array.from(alone.textEmbedding)), `${prompt} embedding`).toBeLessThanOrEqual(1e-6);
      expect(got.understanding?.group ?? null, `${prompt} understood pair`).toBe(alone.understanding?.group ?? null);
      expect(maxAbsDiff(got.reference, Array.from(alone.reference)), `${prompt} reference`).toBeLessThanOrEqual(1e-5);
    }
  });

  it("refuses an NFE outside the manifest's range, though the grid would allow it", async () => {
    const max = ctx.manifest.controls.nfe.max;
    expect(max).toBeLessThan(ctx.manifest.sampler.grid.length - 1);
    const params = { prompt: 'a person walks', nfe: max + 1, omega: 2, seed: 3, seconds: 2 };
    await expect(generateMotion(ctx, params, null)).rejects.toThrow(`nfe must be an integer in [1, ${max}], got ${max + 1}`);
  });

  it('labels an empty prompt as unconditional and encodes it as [CLS] [SEP]', async () => {
    const motion = await generateMotion(ctx, { prompt: '   ', nfe: 1, omega: 0, seed: 0, seconds: 1 }, null);
    expect(motion.condition.unconditional).toBe(true);
    expect(motion.condition.tokenCount).toBe(2);
    expect(motion.frames).toBe(manifest.motion.fps);
  });
});
