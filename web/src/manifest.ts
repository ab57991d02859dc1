/**
 * Types for public/models/manifest.json (docs/CONTRACT.md, "Manifest") and a
 * validator that turns a bad file into one error listing every problem by path.
 * Keys beyond the contract are ignored so the exporter can add fields safely.
 */

import { qualityProblems, type QualityEntry } from './quality';
import { textEmbeddingProblems, type TextEmbeddingTable } from './textEmbeddings';
import { understandingProblems, type UnderstandingEntry } from './text/understanding';
import type { WebGraphEntry } from './runtime/webGraph';

export const MODEL_KEYS = ['text_encoder', 'cluster', 'denoiser', 'decoder'] as const;
export type ModelKey = (typeof MODEL_KEYS)[number];

export interface TensorSpec {
  readonly name: string;
  readonly dtype: string;
  readonly shape: readonly (string | number)[];
}

export interface ModelEntry {
  readonly file: string;
  readonly bytes: number;
  readonly sha256: string;
  readonly precision: 'int8' | 'fp32';
  readonly inputs: readonly TensorSpec[];
  readonly outputs: readonly TensorSpec[];
  /** The model's web form (runtime/webGraph.ts); absent for the cluster and in older exports. */
  readonly web_graph?: WebGraphEntry;
}

export interface RangeControl {
  readonly min: number;
  readonly max: number;
  readonly default: number;
  readonly step?: number;
}

export interface Manifest {
  readonly format_version: 1;
  readonly name: string;
  readonly created: string;
  readonly git_commit: string;
  readonly licence: { readonly code: string; readonly models: string; readonly attribution: string };
  readonly training_data: string;
  readonly motion: {
    readonly fps: number;
    readonly min_frames: number;
    readonly max_frames: number;
    readonly joint_names: readonly string[];
    readonly parents: readonly number[];
    /** (22, 3) metres, T-pose facing +Z. */
    readonly rest_pose: readonly (readonly number[])[];
    readonly feature_dim: number;
  };
  readonly latent: { readonly tokens: number; readonly dim: number; readonly levels: number };
  readonly text: {
    readonly embedding_dim: number;
    readonly max_tokens: number;
    readonly tokenizer: string;
    readonly tokenizer_config: string;
    readonly unconditional_prompt: string;
  };
  readonly sampler: {
    readonly beta0: number;
    readonly beta1: number;
    readonly eps: number;
    readonly T: number;
    readonly N: number;
    readonly rho: number;
    readonly eta: number;
    readonly time_scale: number;
    readonly grid: readonly number[];
  };
  readonly controls: {
    readonly nfe: RangeControl;
    readonly omega: RangeControl;
    readonly seconds: RangeControl;
    readonly seed: RangeControl;
  };
  readonly models: Readonly<Record<ModelKey, ModelEntry>>;
  readonly examples: readonly string[];
  /** Precomputed embeddings of the unconditional prompt and the examples (textEmbeddings.ts); absent in older exports. */
  readonly text_embeddings?: TextEmbeddingTable;
  /** The label table (text/understanding.ts, docs/CONTRACT.md "Label table"); absent in older exports. */
  readonly understanding?: UnderstandingEntry;
  /** What each NFE and ω buys, measured on these files (quality.ts); absent until measured. */
  readonly quality?: QualityEntry;
  /** The planner's lexicon beside the manifest (text/plan.ts, docs/PLAN.md); absent in older exports. */
  readonly plan?: { readonly file: string; readonly bytes: number; readonly sha256: string };
}

export class ManifestError extends Error {
  constructor(readonly problems: readonly string[]) {
    super(`manifest.json is invalid (re-run the export to rewrite it):\n- ${problems.join('\n- ')}`);
    this.name = 'ManifestError';
  }
}

type Json = unknown;

/** Collects problems with their JSON path so one message can list them all. */
class Checker {
  readonly problems: string[] = [];

  object(value: Json, path: string): Record<string, Json> | null {
    if (typeof value === 'object' && value !== null && !Array.isArray(value)) return value as Record<string, Json>;
    this.problems.push(`${path} must be an object, got ${describe(value)}`);
    return null;
  }

  field(parent: Record<string, Json> | null, key: string, path: string): Json {
    if (parent === null) return undefined;
    if (!(key in parent)) this.problems.push(`${path}.${key} is missing`);
    return parent[key];
  }

  string(value: Json, path: string): void {
    if (typeof value !== 'string') this.problems.push(`${path} must be a string, got ${describe(value)}`);
  }

  number(value: Json, path: string, opts: { integer?: boolean; min?: number; max?: number } = {}): value is number {
    if (typeof value !== 'number' || !Number.isFinite(value)) {
      this.problems.push(`${path} must be a finite number, got ${describe(value)}`);
      return false;
    }
    if (opts.integer && !Number.isInteger(value)) this.problems.push(`${path} must be an integer, got ${value}`);
    else if (opts.min !== undefined && value < opts.min) this.problems.push(`${path} must be >= ${opts.min}, got ${value}`);
    else if (opts.max !== undefined && value > opts.max) this.problems.push(`${path} must be <= ${opts.max}, got ${value}`);
    else return true;
    return false;
  }

  array(value: Json, path: string, length?: number): Json[] | null {
    if (!Array.isArray(value)) {
      this.problems.push(`${path} must be an array, got ${describe(value)}`);
      return null;
    }
    if (length !== undefined && value.length !== length) {
      this.problems.push(`${path} must have ${length} entries, got ${value.length}`);
    }
    return value;
  }
}

function describe(value: Json): string {
  if (value === undefined) return 'nothing';
  if (value === null) return 'null';
  if (Array.isArray(value)) return `an array of ${value.length}`;
  if (typeof value === 'string') return `"${value.length > 40 ? `${value.slice(0, 40)}...` : value}"`;
  if (typeof value === 'object') return 'an object';
  return String(value);
}

const SHA256_HEX = /^[0-9a-f]{64}$/;
/** File names beside the manifest: no folders, so a manifest cannot point outside public/models/. */
const PLAIN_FILE_NAME = /^[A-Za-z0-9._-]+$/;

/** manifest.plan: the lexicon's file beside the manifest, its size and sha256 (the page checks both). */
function checkPlan(ck: Checker, plan: Record<string, Json> | null): void {
  if (!plan) return;
  checkFileName(ck, ck.field(plan, 'file', 'plan'), 'plan.file');
  ck.number(ck.field(plan, 'bytes', 'plan'), 'plan.bytes', { integer: true, min: 1 });
  const sha = ck.field(plan, 'sha256', 'plan');
  if (typeof sha !== 'string' || !SHA256_HEX.test(sha)) ck.problems.push(`plan.sha256 must be 64 lower-case hex digits, got ${describe(sha)}`);
}

function checkFileName(ck: Checker, value: Json, path: string): void {
  ck.string(value, path);
  if (typeof value === 'string' && (!PLAIN_FILE_NAME.test(value) || value.startsWith('.'))) {
    ck.problems.push(`${path} must be a plain file name beside manifest.json, got "${value}"`);
  }
}

function checkMotion(ck: Checker, motion: Record<string, Json> | null): void {
  const p = 'motion';
  for (const key of ['fps', 'min_frames', 'max_frames', 'feature_dim']) {
    ck.number(ck.field(motion, key, p), `${p}.${key}`, { integer: true, min: 1 });
  }
  const names = ck.array(ck.field(motion, 'joint_names', p), `${p}.joint_names`);
  const joints = names?.length ?? 0;
  names?.forEach((n, i) => ck.string(n, `${p}.joint_names[${i}]`));
  const parents = ck.array(ck.field(motion, 'parents', p), `${p}.parents`, joints);
  parents?.forEach((parent, i) => {
    // A parent must come earlier so forward kinematics can run in index order.
    if (ck.number(parent, `${p}.parents[${i}]`, { integer: true, min: -1 }) && parent >= i) {
      ck.problems.push(`${p}.parents[${i}] must point to an earlier joint, got ${parent}`);
    }
  });
  const rest = ck.array(ck.field(motion, 'rest_pose', p), `${p}.rest_pose`, joints);
  rest?.forEach((xyz, i) => ck.array(xyz, `${p}.rest_pose[${i}]`, 3)?.forEach((v, a) => ck.number(v, `${p}.rest_pose[${i}][${a}]`)));
  if (motion && typeof motion.min_frames === 'number' && typeof motion.max_frames === 'number' && motion.min_frames > motion.max_frames) {
    ck.problems.push(`motion.min_frames (${motion.min_frames}) must not exceed motion.max_frames (${motion.max_frames})`);
  }
}

function checkSampler(ck: Checker, sampler: Record<string, Json> | null): void {
  const p = 'sampler';
  for (const key of ['beta0', 'beta1', 'eps', 'T', 'rho', 'eta', 'time_scale']) ck.number(ck.field(sampler, key, p), `${p}.${key}`);
  const n = ck.field(sampler, 'N', p);
  const gridSize = ck.number(n, `${p}.N`, { integer: true, min: 2 }) ? n : undefined;
  const grid = ck.array(ck.field(sampler, 'grid', p), `${p}.grid`, gridSize);
  if (!grid || !grid.every((t, i) => ck.number(t, `${p}.grid[${i}]`))) return;
  const times = grid as number[];
  if (times.some((t, i) => i > 0 && t <= (times[i - 1] as number))) ck.problems.push(`${p}.grid must be strictly ascending`);
  const tolerance = 1e-9;
  if (sampler && typeof sampler.eps === 'number' && Math.abs((times[0] ?? NaN) - sampler.eps) > tolerance) {
    ck.problems.push(`${p}.grid[0] must equal sampler.eps (${sampler.eps}), got ${times[0]}`);
  }
  if (sampler && typeof sampler.T === 'number' && Math.abs((times[times.length - 1] ?? NaN) - sampler.T) > tolerance) {
    ck.problems.push(`${p}.grid[N-1] must equal sampler.T (${sampler.T}), got ${times[times.length - 1]}`);
  }
}

function checkControls(ck: Checker, controls: Record<string, Json> | null, gridSize: number | undefined): void {
  for (const key of ['nfe', 'omega', 'seconds', 'seed']) {
    const p = `controls.${key}`;
    const c = ck.object(ck.field(controls, key, 'controls'), p);
    if (c === null) continue;
    const integer = key === 'nfe' || key === 'seed';
    const ok = ['min', 'max', 'default'].map((k) => ck.number(ck.field(c, k, p), `${p}.${k}`, { integer })).every(Boolean);
    if ('step' in c) ck.number(c.step, `${p}.step`, { min: Number.MIN_VALUE });
    if (!ok) continue;
    const { min, max, default: def } = c as { min: number; max: number; default: number };
    if (!(min <= def && def <= max)) ck.problems.push(`${p} needs min <= default <= max, got ${min}, ${def}, ${max}`);
  }
  const nfe = controls?.nfe as Record<string, Json> | undefined;
  if (gridSize !== undefined && typeof nfe?.max === 'number' && nfe.max > gridSize - 1) {
    ck.problems.push(`controls.nfe.max (${nfe.max}) must be below sampler.N (${gridSize})`);
  }
  if (typeof nfe?.min === 'number' && nfe.min < 1) ck.problems.push(`controls.nfe.min must be >= 1, got ${nfe.min}`);
  const seed = controls?.seed as Record<string, Json> | undefined;
  if (typeof seed?.max === 'number' && (seed.max > 4294967295 || (typeof seed.min === 'number' && seed.min < 0))) {
    ck.problems.push('controls.seed must lie within [0, 4294967295] (a uint32 noise seed)');
  }
}

function checkModels(ck: Checker, models: Record<string, Json> | null): void {
  for (const key of MODEL_KEYS) {
    const p = `models.${key}`;
    const m = ck.object(ck.field(models, key, 'models'), p);
    if (m === null) continue;
    checkFileName(ck, ck.field(m, 'file', p), `${p}.file`);
    ck.number(ck.field(m, 'bytes', p), `${p}.bytes`, { integer: true, min: 1 });
    const sha = ck.field(m, 'sha256', p);
    if (typeof sha !== 'string' || !SHA256_HEX.test(sha)) {
      ck.problems.push(`${p}.sha256 must be 64 lower-case hex digits, got ${describe(sha)}`);
    }
    const precision = ck.field(m, 'precision', p);
    if (precision !== 'int8' && precision !== 'fp32') ck.problems.push(`${p}.precision must be "int8" or "fp32", got ${describe(precision)}`);
    for (const side of ['inputs', 'outputs']) {
      ck.array(ck.field(m, side, p), `${p}.${side}`)?.forEach((spec, i) => {
        const s = ck.object(spec, `${p}.${side}[${i}]`);
        ck.string(ck.field(s, 'name', `${p}.${side}[${i}]`), `${p}.${side}[${i}].name`);
      });
    }
    if ('web_graph' in m) checkWebGraph(ck, ck.object(m.web_graph, `${p}.web_graph`), `${p}.web_graph`);
  }
}

function checkWebGraph(ck: Checker, g: Record<string, Json> | null, p: string): void {
  if (g === null) return;
  checkFileName(ck, ck.field(g, 'file', p), `${p}.file`);
  checkFileName(ck, ck.field(g, 'weights', p), `${p}.weights`);
  for (const key of ['bytes', 'weights_bytes']) ck.number(ck.field(g, key, p), `${p}.${key}`, { integer: true, min: 1 });
  for (const key of ['sha256', 'weights_sha256']) {
    const sha = ck.field(g, key, p);
    if (typeof sha !== 'string' || !SHA256_HEX.test(sha)) ck.problems.push(`${p}.${key} must be 64 lower-case hex digits, got ${describe(sha)}`);
  }
  const fixed = ck.object(ck.field(g, 'fixed_dimensions', p), `${p}.fixed_dimensions`);
  for (const [name, size] of Object.entries(fixed ?? {})) ck.number(size, `${p}.fixed_dimensions.${name}`, { integer: true, min: 1 });
  const integers = (value: Json, path: string): void => {
    ck.array(value, path)?.forEach((v, k) => ck.number(v, `${path}[${k}]`, { integer: true, min: 0 }));
  };
  ck.array(ck.field(g, 'tensors', p), `${p}.tensors`)?.forEach((tensor, i) => {
    const tp = `${p}.tensors[${i}]`;
    const t = ck.object(tensor, tp);
    if (t === null) return;
    ck.number(ck.field(t, 'offset', tp), `${tp}.offset`, { integer: true, min: 0 });
    if ('copy' in t) {
      if (ck.array(t.copy, `${tp}.copy`, 2)) integers(t.copy, `${tp}.copy`);
      return;
    }
    for (const key of ['values', 'scales']) ck.number(ck.field(t, key, tp), `${tp}.${key}`, { integer: true, min: 0 });
    for (const key of ['shape', 'scale_shape']) integers(ck.field(t, key, tp), `${tp}.${key}`);
  });
}

/** Validates parsed JSON against the contract; throws ManifestError naming every bad field. */
export function validateManifest(json: Json): Manifest {
  const ck = new Checker();
  const root = ck.object(json, 'manifest');
  if (root === null) throw new ManifestError(ck.problems);
  const version = ck.field(root, 'format_version', 'manifest');
  if (version !== 1) {
    ck.problems.push(`format_version must be 1 (this page reads version 1), got ${describe(version)}`);
    throw new ManifestError(ck.problems);
  }
  for (const key of ['name', 'created', 'git_commit', 'training_data']) ck.string(ck.field(root, key, 'manifest'), key);
  const licence = ck.object(ck.field(root, 'licence', 'manifest'), 'licence');
  for (const key of ['code', 'models', 'attribution']) ck.string(ck.field(licence, key, 'licence'), `licence.${key}`);
  checkMotion(ck, ck.object(ck.field(root, 'motion', 'manifest'), 'motion'));
  const latent = ck.object(ck.field(root, 'latent', 'manifest'), 'latent');
  for (const key of ['tokens', 'dim', 'levels']) ck.number(ck.field(latent, key, 'latent'), `latent.${key}`, { integer: true, min: 1 });
  const text = ck.object(ck.field(root, 'text', 'manifest'), 'text');
  ck.number(ck.field(text, 'embedding_dim', 'text'), 'text.embedding_dim', { integer: true, min: 1 });
  // 3 is the least that holds [CLS], one word piece and [SEP].
  ck.number(ck.field(text, 'max_tokens', 'text'), 'text.max_tokens', { integer: true, min: 3 });
  checkFileName(ck, ck.field(text, 'tokenizer', 'text'), 'text.tokenizer');
  checkFileName(ck, ck.field(text, 'tokenizer_config', 'text'), 'text.tokenizer_config');
  ck.string(ck.field(text, 'unconditional_prompt', 'text'), 'text.unconditional_prompt');
  const sampler = ck.object(ck.field(root, 'sampler', 'manifest'), 'sampler');
  checkSampler(ck, sampler);
  const gridSize = typeof sampler?.N === 'number' ? sampler.N : undefined;
  checkControls(ck, ck.object(ck.field(root, 'controls', 'manifest'), 'controls'), gridSize);
  checkModels(ck, ck.object(ck.field(root, 'models', 'manifest'), 'models'));
  ck.array(ck.field(root, 'examples', 'manifest'), 'examples')?.forEach((e, i) => ck.string(e, `examples[${i}]`));
  ck.problems.push(...textEmbeddingProblems(root, text?.embedding_dim, (root.models as { text_encoder?: { sha256?: unknown } } | undefined)?.text_encoder?.sha256));
  ck.problems.push(...understandingProblems(root, text?.embedding_dim));
  ck.problems.push(...qualityProblems(root));
  if ('plan' in root) checkPlan(ck, ck.object(root.plan as Json, 'plan'));
  if (ck.problems.length > 0) throw new ManifestError(ck.problems);
  return json as Manifest;
}

/** Frames for a duration: round(seconds * fps) clamped to the trained range. */
export function framesForSeconds(manifest: Manifest, seconds: number): number {
  const { fps, min_frames, max_frames } = manifest.motion;
  return Math.min(max_frames, Math.max(min_frames, Math.round(seconds * fps)));
}
