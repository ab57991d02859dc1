/**
 * Text -> latent loop -> joints for one request, on sessions from runtime/session.ts.
 * Holds no state between calls: the worker owns the loaded models and the
 * one-entry text cache and passes them in.
 */
import type { Manifest } from './manifest';
import { framesForSeconds } from './manifest';
import { gaussians } from './noise';
import { sample, type SamplerStep } from './sampler';
import type { ModelSession } from './runtime/session';
import type { PrecomputedText } from './textEmbeddings';
import type { PromptTokenizer } from './tokenizer';
import { labelTableOf, understand, type Understanding } from './text/understanding';
import type { GenerateParams, StageTimings } from './protocol';

export interface LoadedModels {
  readonly textEncoder: ModelSession;
  readonly cluster: ModelSession;
  readonly denoiser: ModelSession;
  readonly decoder: ModelSession;
}

export interface PipelineContext {
  readonly manifest: Manifest;
  /** null while it still loads: then only prompts in `precomputed` can be encoded. */
  readonly tokenizer: PromptTokenizer | null;
  readonly models: LoadedModels;
  /** The manifest's precomputed embeddings by trimmed prompt (textEmbeddings.ts); they win over the encoder. */
  readonly precomputed?: ReadonlyMap<string, PrecomputedText>;
  /**
   * Awaited before every model call. It yields to the event loop so newer
   * requests can arrive, and throws SupersededError (latestOnly.ts) when one has.
   */
  readonly checkpoint: () => Promise<void>;
}

/** The prompt's encoding: reused while only the sliders change. */
export interface TextCondition {
  readonly prompt: string;
  readonly unconditional: boolean;
  readonly tokenCount: number;
  readonly droppedTokens: number;
  /** The embedding came from the manifest's table (encodeMs is then 0), not from the encoder. */
  readonly precomputed: boolean;
  /**
   * (1, 384) what the cluster model and the denoiser get: the anchor of the (action, style) the
   * manifest's label table recognises in the prompt (text/understanding.ts), or the prompt's own
   * embedding when there is no table or the prompt is empty (as Python's generate).
   */
  readonly embedding: Float32Array;
  /** (1, 384) the prompt's own L2-normalised sentence embedding (encoder or precomputed table). */
  readonly textEmbedding: Float32Array;
  /** What the label table made of textEmbedding; null without a table or for the empty prompt. */
  readonly understanding: Understanding | null;
  /** (1, n, d) cluster reference for the denoiser. */
  readonly reference: Float32Array;
  readonly encodeMs: number;
  readonly clusterMs: number;
}

export interface Motion {
  /** (n, d) final z0 of the sampler, float64. */
  readonly latent: Float64Array;
  /** (frames, 22, 3) metres, Y up, flat row-major. */
  readonly joints: Float32Array;
  readonly frames: number;
  readonly fps: number;
  readonly condition: TextCondition;
  readonly timings: StageTimings;
}

const now = (): number => performance.now();

/** True when encodeText can run without the text encoder and tokenizer (the prompt is in the table). */
export function hasPrecomputed(ctx: Pick<PipelineContext, 'manifest' | 'precomputed'>, prompt: string): boolean {
  return ctx.precomputed?.has(encoderPrompt(ctx.manifest, prompt)) ?? false;
}

/** What the encoder reads for a prompt: trimmed, the unconditional prompt for an empty one. */
function encoderPrompt(manifest: Manifest, prompt: string): string {
  const trimmed = prompt.trim();
  return trimmed.length === 0 ? manifest.text.unconditional_prompt.trim() : trimmed;
}

/**
 * Runs text encoder and cluster model. An empty prompt becomes the unconditional prompt.
 * A prompt in ctx.precomputed takes its embedding from there unless `usePrecomputed` is false
 * (the latency sweep times the encoder itself).
 */
export async function encodeText(ctx: PipelineContext, prompt: string, usePrecomputed = true): Promise<TextCondition> {
  return (await encodeTexts(ctx, [prompt], usePrecomputed))[0] as TextCondition;
}

/**
 * encodeText for several prompts with one text-encoder call for those not in the table: their
 * token ids padded to the longest with [PAD] and attention mask 0 there, which the graph's
 * masked mean pooling ignores (rows match single calls to 3e-7, tests/web/pipeline.test.ts).
 * A batch of 2 costs about 1.2 single calls and a batch of 6 about 3.3 (onnxruntime-web WASM,
 * 1 thread, 12 tokens), so a timeline encodes its prompts in batches (worker.ts runTimeline).
 * Each prompt's encodeMs is its share of the batch's call.
 */
export async function encodeTexts(ctx: PipelineContext, prompts: readonly string[], usePrecomputed = true): Promise<TextCondition[]> {
  const t0 = now();
  const tables = prompts.map((prompt) => (usePrecomputed ? ctx.precomputed?.get(encoderPrompt(ctx.manifest, prompt)) : undefined));
  const toEncode = prompts.flatMap((prompt, i) => (tables[i] ? [] : [i]));
  const encoded = new Map<number, { embedding: Float32Array; tokenCount: number; droppedTokens: number }>();
  if (toEncode.length > 0) {
    const tokenizer = ctx.tokenizer;
    if (!tokenizer) throw new Error('the tokenizer is still loading');
    const tokens = toEncode.map((i) => tokenizer.encode(encoderPrompt(ctx.manifest, prompts[i] as string)));
    const length = Math.max(...tokens.map((t) => t.ids.length));
    const ids = new BigInt64Array(tokens.length * length).fill(BigInt(tokenizer.padId));
    const mask = new BigInt64Array(tokens.length * length);
    tokens.forEach((t, row) => {
      t.ids.forEach((id, j) => {
        ids[row * length + j] = BigInt(id);
        mask[row * length + j] = 1n;
      });
    });
    await ctx.checkpoint();
    const out = await ctx.models.textEncoder.run({
      input_ids: { data: ids, dims: [tokens.length, length] },
      attention_mask: { data: mask, dims: [tokens.length, length] },
    });
    const all = single(out, 'embedding', 'text encoder');
    const dim = all.length / tokens.length;
    tokens.forEach((t, row) => {
      encoded.set(toEncode[row] as number, { embedding: all.slice(row * dim, (row + 1) * dim), tokenCount: t.ids.length, droppedTokens: t.droppedTokens });
    });
  }
  const encodeShareMs = toEncode.length > 0 ? (now() - t0) / toEncode.length : 0;
  const conditions: TextCondition[] = [];
  for (const [i, prompt] of prompts.entries()) {
    const table = tables[i];
    const own = encoded.get(i);
    const embedding = table ? Float32Array.from(table.embedding) : (own as { embedding: Float32Array }).embedding;
    const unconditional = prompt.trim().length === 0;
    const labels = unconditional ? null : labelTableOf(ctx.manifest.understanding, ctx.manifest.text.embedding_dim);
    const understanding = labels ? understand(embedding, labels) : null;
    const conditioning = understanding?.conditioning ?? embedding;
    await ctx.checkpoint();
    const t2 = now();
    const reference = single(await ctx.models.cluster.run({ embedding: { data: conditioning, dims: [1, conditioning.length] } }), 'reference', 'cluster');
    conditions.push({
      prompt: prompt.trim(),
      unconditional,
      tokenCount: table ? table.tokens : (own as { tokenCount: number }).tokenCount,
      droppedTokens: own?.droppedTokens ?? 0,
      precomputed: table !== undefined,
      embedding: conditioning,
      textEmbedding: embedding,
      understanding,
      reference,
      encodeMs: table ? 0 : encodeShareMs,
      clusterMs: now() - t2,
    });
  }
  return conditions;
}

/**
 * Samples a latent with the consistency sampler and decodes it to joints.
 * `cached` is reused when it encodes the same prompt (its timings are then reported as cached).
 */
export async function generateMotion(ctx: PipelineContext, params: GenerateParams, cached: TextCondition | null, usePrecomputed = true): Promise<Motion> {
  const { manifest } = ctx;
  const start = now();
  // A cached encoding is reused only when it came the way this call would get it (table or encoder).
  const wantTable = usePrecomputed && hasPrecomputed(ctx, params.prompt);
  const reuse = cached !== null && cached.prompt === params.prompt.trim() && cached.precomputed === wantTable;
  const condition = reuse ? cached : await encodeText(ctx, params.prompt, usePrecomputed);
  const { tokens, dim } = manifest.latent;
  const latentDims = [1, tokens, dim];
  const noise = gaussians(params.seed, params.nfe * tokens * dim);
  const stepsMs: number[] = [];
  const denoise = async (x: Float32Array, step: SamplerStep): Promise<Float32Array> => {
    await ctx.checkpoint();
    const t0 = now();
    const out = await ctx.models.denoiser.run({
      sample: { data: x, dims: latentDims },
      timestep: { data: Float32Array.of(step.t), dims: [1] },
      embedding: { data: condition.embedding, dims: [1, condition.embedding.length] },
      omega: { data: Float32Array.of(params.omega), dims: [1] },
      reference: { data: condition.reference, dims: latentDims },
    });
    stepsMs.push(now() - t0);
    return single(out, 'denoised', 'denoiser');
  };
  // the product's NFE range is the manifest's (the grid alone would allow 1 to N - 1)
  const z0 = await sample(manifest.sampler, params.nfe, noise, denoise, manifest.controls.nfe);
  const frames = framesForSeconds(manifest, params.seconds);
  await ctx.checkpoint();
  const t0 = now();
  const decoded = await ctx.models.decoder.run({
    latent: { data: Float32Array.from(z0), dims: latentDims },
    length: { data: BigInt64Array.of(BigInt(frames)), dims: [1] },
  });
  const joints = single(decoded, 'joints', 'decoder');
  const decodeMs = now() - t0;
  const jointCount = manifest.motion.joint_names.length;
  if (joints.length !== frames * jointCount * 3) {
    throw new Error(`decoder returned ${joints.length} values, expected ${frames} frames x ${jointCount} joints x 3`);
  }
  return {
    latent: z0,
    joints,
    frames,
    fps: manifest.motion.fps,
    condition,
    timings: {
      textCached: reuse,
      textPrecomputed: condition.precomputed,
      encodeMs: reuse ? 0 : condition.encodeMs,
      clusterMs: reuse ? 0 : condition.clusterMs,
      stepsMs,
      decodeMs,
      totalMs: now() - start,
    },
  };
}

function single(outputs: Record<string, Float32Array>, name: string, model: string): Float32Array {
  const value = outputs[name];
  if (!value) throw new Error(`${model} has no output "${name}" (outputs: ${Object.keys(outputs).join(', ')})`);
  return value;
}
