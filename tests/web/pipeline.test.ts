/**
 * The real exported ONNX models in Node through web/src/runtime/session.ts
 * (onnxruntime-web, WASM, one thread) and web/src/pipeline.ts, against the
 * final latent and joints that Python recorded in tests/vectors/sampler_trace.json.
 */
import { readFileSync } from 'node:fs';
import { join } from 'node:path';
import { beforeAll, describe, expect, it } from 'vitest';
import { MODEL_KEYS, validateManifest, type Manifest } from '../../web/src/manifest';
import { verifyAsset } from '../../web/src/assets';
import { generateMotion, type LoadedModels, type PipelineContext } from '../../web/src/pipeline';
import { initRuntime, type ModelSession } from '../../web/src/runtime/session';
import { PromptTokenizer } from '../../web/src/tokenizer';
import { MODELS_DIR, missingReason, modelsPresent, readJson, vectorCases, vectorsPresent } from './helpers/files';

interface TraceCase {
  prompt: string;
  /** (384,) text encoder output recorded by Python (newer traces). */
  embedding?: number[];
  nfe: number;
  omega: number;
  seed: number;
  latent: number[];
  joints: number[];
  frames: number;
}

/**
 * WASM kernels and Python's native CPU kernels round differently (and int8 kernels
 * differ more); the sampler feeds each step's output back, so allow float32 drift
 * well below anything visible: 1e-3 in latent units, 2 mm on joints.
 */
const EMBEDDING_TOLERANCE = 1e-4;
const LATENT_TOLERANCE = 1e-3;
const JOINT_TOLERANCE_M = 2e-3;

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
      sessions[key] = await runtime.createSession(spec.file, bytes);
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

  it("reproduces the trace's final latent and joints", async () => {
    const cases = vectorCases<TraceCase>('sampler_trace.json');
    for (const trace of cases) {
      const label = `"${trace.prompt}" nfe=${trace.nfe} omega=${trace.omega} seed=${trace.seed}`;
      const motion = await generateMotion(ctx, {
        prompt: trace.prompt,
        nfe: trace.nfe,
        omega: trace.omega,
        seed: trace.seed,
        seconds: trace.frames / manifest.motion.fps,
      }, null);
      expect(motion.frames, `${label} frames`).toBe(trace.frames);
      expect(motion.timings.stepsMs, `${label} denoiser calls`).toHaveLength(trace.nfe);
      if (trace.embedding) {
        expect(maxAbsDiff(motion.condition.embedding, trace.embedding), `${label} embedding max abs error`).toBeLessThanOrEqual(EMBEDDING_TOLERANCE);
      }
      expect(maxAbsDiff(motion.latent, trace.latent), `${label} latent max abs error`).toBeLessThanOrEqual(LATENT_TOLERANCE);
      expect(maxAbsDiff(motion.joints, trace.joints), `${label} joints max abs error (m)`).toBeLessThanOrEqual(JOINT_TOLERANCE_M);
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

  it('labels an empty prompt as unconditional and encodes it as [CLS] [SEP]', async () => {
    const motion = await generateMotion(ctx, { prompt: '   ', nfe: 1, omega: 0, seed: 0, seconds: 1 }, null);
    expect(motion.condition.unconditional).toBe(true);
    expect(motion.condition.tokenCount).toBe(2);
    expect(motion.frames).toBe(manifest.motion.fps);
  });
});
