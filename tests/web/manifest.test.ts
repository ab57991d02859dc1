import { join } from 'node:path';
import { describe, expect, it } from 'vitest';
import { framesForSeconds, ManifestError, validateManifest, type Manifest } from '../../web/src/manifest';
import { MODELS_DIR, missingReason, modelsPresent, readJson } from './helpers/files';

/** A small manifest that satisfies the contract, as the base the bad cases break. */
function goodManifest(): Record<string, unknown> {
  const joints = ['pelvis', 'left_hip', 'right_hip'];
  const model = (file: string) => ({ file, bytes: 10, sha256: 'a'.repeat(64), precision: 'fp32', inputs: [{ name: 'x', dtype: 'float32', shape: ['B'] }], outputs: [] });
  return {
    format_version: 1,
    name: 'test',
    created: '2025-01-01',
    git_commit: 'abc',
    licence: { code: 'Apache-2.0', models: 'CC BY-NC 4.0', attribution: 'Bandai Namco Research Motion dataset' },
    training_data: 'Bandai Namco Research Motion dataset',
    motion: { fps: 20, min_frames: 20, max_frames: 196, joint_names: joints, parents: [-1, 0, 0], rest_pose: [[0, 1, 0], [0.1, 0.9, 0], [-0.1, 0.9, 0]], feature_dim: 263 },
    latent: { tokens: 1, dim: 256, levels: 1 },
    text: { embedding_dim: 384, max_tokens: 128, tokenizer: 'tokenizer.json', tokenizer_config: 'tokenizer_config.json', unconditional_prompt: '' },
    sampler: { beta0: 0.1, beta1: 20, eps: 0.002, T: 1, N: 3, rho: 7, eta: 0, time_scale: 1000, grid: [0.002, 0.5, 1] },
    controls: {
      nfe: { min: 1, max: 2, default: 2 },
      omega: { min: 0, max: 8, default: 4, step: 0.5 },
      seconds: { min: 1, max: 9.8, default: 4, step: 0.1 },
      seed: { min: 0, max: 4294967295, default: 0 },
    },
    models: { text_encoder: model('text_encoder.onnx'), cluster: model('cluster.onnx'), denoiser: model('denoiser.onnx'), decoder: model('decoder.onnx') },
    examples: ['a person walks'],
  };
}

/** A quality entry (quality.ts) whose first NFE point takes `point`'s fields. */
function quality(point: Record<string, unknown>): Record<string, unknown> {
  const p = (extra: Record<string, unknown>) => ({ share: 0.9, ci: [0.85, 0.95], variety: 0.2, ...extra });
  return {
    measure: 'share performed', command: 'mlct bench pairs', date: '2026-12-25', pairs: 197, seeds: 4,
    nfe_sweep: { omega: 4, points: [p({ nfe: 1, ...point }), p({ nfe: 2 })] },
    omega_sweep: { nfe: 2, points: [p({ omega: 0 }), p({ omega: 4 })] },
  };
}

/** Applies `edit` to a fresh good manifest and returns the validation error's message. */
function problemsOf(edit: (m: any) => void): string {
  const manifest = goodManifest();
  edit(manifest);
  try {
    validateManifest(manifest);
  } catch (error) {
    expect(error).toBeInstanceOf(ManifestError);
    return (error as Error).message;
  }
  throw new Error('expected the manifest to be rejected');
}

describe('validateManifest', () => {
  it('accepts a manifest that follows the contract, and ignores extra keys', () => {
    const m = goodManifest();
    m.stats = { mean: [] };
    expect(validateManifest(m).name).toBe('test');
    m.quality = quality({});
    expect(validateManifest(m).quality?.nfe_sweep.points[0]?.share).toBe(0.9);
  });

  it.skipIf(!modelsPresent())(`accepts the exported public/models/manifest.json${modelsPresent() ? '' : ` (skipped: ${missingReason('public/models/manifest.json')})`}`, () => {
    const manifest = validateManifest(readJson(join(MODELS_DIR, 'manifest.json')));
    expect(manifest.motion.joint_names).toHaveLength(22);
  });

  it.each([
    ['an unknown format version', () => problemsOf((m) => Object.assign(m, { format_version: 2 })), /format_version must be 1/],
    ['a missing section', () => problemsOf((m) => delete m.sampler), /sampler is missing/],
    ['a missing model', () => problemsOf((m) => delete m.models.denoiser), /models\.denoiser is missing/],
    ['a bad sha256', () => problemsOf((m) => (m.models.decoder.sha256 = 'XYZ')), /models\.decoder\.sha256 must be 64 lower-case hex digits/],
    ['a file outside the models folder', () => problemsOf((m) => (m.models.cluster.file = '../secret.onnx')), /models\.cluster\.file must be a plain file name/],
    ['a grid of the wrong length', () => problemsOf((m) => (m.sampler.grid = [0.002, 1])), /sampler\.grid must have 3 entries, got 2/],
    ['a descending grid', () => problemsOf((m) => (m.sampler.grid = [0.002, 1, 0.5])), /sampler\.grid must be strictly ascending/],
    ['a grid that does not start at eps', () => problemsOf((m) => (m.sampler.grid = [0.01, 0.5, 1])), /grid\[0\] must equal sampler\.eps/],
    ['a default outside its range', () => problemsOf((m) => (m.controls.omega.default = 9)), /controls\.omega needs min <= default <= max/],
    ['nfe beyond the grid', () => problemsOf((m) => (m.controls.nfe.max = 3)), /controls\.nfe\.max \(3\) must be below sampler\.N \(3\)/],
    ['a parent after its child', () => problemsOf((m) => (m.motion.parents = [-1, 2, 0])), /motion\.parents\[1\] must point to an earlier joint/],
    ['a rest pose of the wrong size', () => problemsOf((m) => m.motion.rest_pose.pop()), /motion\.rest_pose must have 3 entries, got 2/],
    ['a string where a number goes', () => problemsOf((m) => (m.latent.dim = '256')), /latent\.dim must be a finite number, got "256"/],
    ['a quality share above 1', () => problemsOf((m) => (m.quality = quality({ share: 1.5 }))), /quality\.nfe_sweep\.points\[0\]\.share must be a number in \[0, 1\]/],
    ['a quality interval upside down', () => problemsOf((m) => (m.quality = quality({ ci: [0.9, 0.8] }))), /quality\.nfe_sweep\.points\[0\]\.ci must be \[low, high\]/],
    ['a quality sweep with no points', () => problemsOf((m) => (m.quality = { ...quality({}), omega_sweep: { nfe: 2, points: [] } })), /quality\.omega_sweep\.points must be a non-empty array/],
  ])('rejects %s with a message naming the field', (_name, run, expected) => {
    const message = run();
    expect(message).toMatch(expected);
    expect(message).toMatch(/^manifest\.json is invalid/);
  });

  it('lists every problem at once', () => {
    const message = problemsOf((m) => {
      delete m.examples;
      m.latent.tokens = 0;
    });
    expect(message).toMatch(/examples is missing/);
    expect(message).toMatch(/latent\.tokens must be >= 1/);
  });

  it('rejects JSON that is not an object', () => {
    expect(() => validateManifest([1, 2])).toThrow(/manifest must be an object, got an array of 2/);
    expect(() => validateManifest(null)).toThrow(ManifestError);
  });
});

describe('framesForSeconds', () => {
  const manifest = validateManifest(goodManifest()) as Manifest;
  it('rounds to whole frames and clamps to the trained range', () => {
    expect(framesForSeconds(manifest, 4)).toBe(80);
    expect(framesForSeconds(manifest, 4.04)).toBe(81);
    expect(framesForSeconds(manifest, 0.2)).toBe(20);
    expect(framesForSeconds(manifest, 60)).toBe(196);
  });
});
