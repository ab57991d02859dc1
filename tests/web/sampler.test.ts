import { join } from 'node:path';
import { describe, expect, it } from 'vitest';
import { validateManifest } from '../../web/src/manifest';
import { alpha, linspace, modelInput, roundHalfEven, sample, samplerSteps, sigma, stepIndices, type SamplerConstants } from '../../web/src/sampler';
import { gaussians } from '../../web/src/noise';
import { MODELS_DIR, missingReason, modelsPresent, readJson, vectorCases, vectorsPresent, VECTORS_DIR } from './helpers/files';

interface TraceStep {
  index: number;
  t: number;
  alpha: number;
  sigma: number;
  model_input: number[];
  model_output: number[];
}

interface TraceCase {
  prompt: string;
  nfe: number;
  omega: number;
  seed: number;
  noise: number[];
  steps: TraceStep[];
  latent: number[];
}

interface Schedule {
  t: number[];
  alpha: number[];
  sigma: number[];
  indices: Record<string, number[]>;
}

const haveTrace = vectorsPresent('sampler_trace.json') && modelsPresent();
const haveSchedule = vectorsPresent('schedule.json') && modelsPresent();
const skipNote = (have: boolean, file: string) => (have ? '' : ` (skipped: ${missingReason(modelsPresent() ? file : 'public/models/manifest.json')})`);

function constants(): SamplerConstants {
  return validateManifest(readJson(join(MODELS_DIR, 'manifest.json'))).sampler;
}

/** float32 rounding happens only at the model boundary, so inputs agree to float32 precision. */
function expectClose(actual: ArrayLike<number>, expected: readonly number[], tolerance: number, what: string): void {
  expect(actual.length, `${what}: length`).toBe(expected.length);
  let worst = 0;
  for (let i = 0; i < expected.length; i++) worst = Math.max(worst, Math.abs((actual[i] as number) - (expected[i] as number)));
  expect(worst, `${what}: max abs error`).toBeLessThanOrEqual(tolerance);
}

describe('sampler schedule', () => {
  it('rounds half to even like numpy', () => {
    expect([0.5, 1.5, 2.5, 24.5, 25.5, 3.49, 3.51].map(roundHalfEven)).toEqual([0, 2, 2, 24, 26, 3, 4]);
  });

  it('builds linspace like numpy (exact endpoints)', () => {
    expect(linspace(49, 0, 3)).toEqual([49, 24.5, 0]);
    expect(linspace(0, 1, 1)).toEqual([0]);
  });

  it('evaluates the model exactly nfe times, from the grid top down', () => {
    expect(stepIndices(50, 2)).toEqual([49, 24, 0]);
    expect(stepIndices(50, 1)).toEqual([49, 0]);
    expect(() => stepIndices(50, 0)).toThrow(/nfe must be an integer in \[1, 49\]/);
    expect(stepIndices(50, 8, { min: 1, max: 8 })).toHaveLength(9);
    expect(() => stepIndices(50, 9, { min: 1, max: 8 })).toThrow(/^nfe must be an integer in \[1, 8\], got 9$/);
  });

  it.skipIf(!haveSchedule)(`equals tests/vectors/schedule.json${skipNote(haveSchedule, 'tests/vectors/schedule.json')}`, () => {
    const c = constants();
    const schedule = readJson(join(VECTORS_DIR, 'schedule.json')) as Schedule;
    expectClose(c.grid, schedule.t, 1e-12, 'grid');
    expectClose(schedule.t.map((t) => alpha(c, t)), schedule.alpha, 1e-12, 'alpha');
    expectClose(schedule.t.map((t) => sigma(c, t)), schedule.sigma, 1e-12, 'sigma');
    for (const [nfe, indices] of Object.entries(schedule.indices)) expect(stepIndices(c.grid.length, Number(nfe)), `indices(${nfe})`).toEqual(indices);
  });
});

describe('nfe range', () => {
  const haveManifest = modelsPresent();
  it.skipIf(!haveManifest)(`is the caller's manifest.controls.nfe${skipNote(haveManifest, 'public/models/manifest.json')}`, async () => {
    const manifest = validateManifest(readJson(join(MODELS_DIR, 'manifest.json')));
    const { min, max } = manifest.controls.nfe;
    const size = manifest.latent.tokens * manifest.latent.dim;
    const identity = async (x: Float32Array) => x;
    await expect(sample(manifest.sampler, max + 1, new Float64Array((max + 1) * size), identity, manifest.controls.nfe)).rejects.toThrow(
      new RegExp(`^nfe must be an integer in \\[${min}, ${max}\\], got ${max + 1}$`),
    );
    expect(await sample(manifest.sampler, max, new Float64Array(max * size), identity, manifest.controls.nfe)).toHaveLength(size);
    // the grid alone would allow more: the limit is the manifest's, not the sampler's
    expect(stepIndices(manifest.sampler.grid.length, max + 1)).toHaveLength(max + 2);
  });
});

describe('sampler trace replay', () => {
  it.skipIf(!haveTrace)(`reproduces every model_input of tests/vectors/sampler_trace.json${skipNote(haveTrace, 'tests/vectors/sampler_trace.json')}`, async () => {
    const c = constants();
    const cases = vectorCases<TraceCase>('sampler_trace.json');
    expect(cases.length).toBeGreaterThan(0);
    for (const trace of cases) {
      const label = `"${trace.prompt}" nfe=${trace.nfe} seed=${trace.seed}`;
      // The trace's noise (rounded to 10 decimals) must be our generator's output for its seed.
      expectClose(gaussians(trace.seed, trace.noise.length), trace.noise, 1e-9, `${label} noise`);
      const steps = samplerSteps(c, trace.nfe);
      expect(steps.map((s) => s.index), `${label} indices`).toEqual(trace.steps.map((s) => s.index));
      steps.forEach((s, k) => {
        const recorded = trace.steps[k] as TraceStep;
        expect(s.t).toBeCloseTo(recorded.t, 12);
        expect(s.alpha).toBeCloseTo(recorded.alpha, 12);
        expect(s.sigma).toBeCloseTo(recorded.sigma, 12);
      });
      // Replay with the recorded model outputs standing in for the denoiser.
      const seen: Float32Array[] = [];
      const latent = await sample(c, trace.nfe, Float64Array.from(trace.noise), async (x, step) => {
        seen.push(x);
        return Float32Array.from((trace.steps[step.k] as TraceStep).model_output);
      });
      // Recorded to 7 decimals and fed as float32: 1e-6 absolute covers both roundings.
      seen.forEach((x, k) => expectClose(x, (trace.steps[k] as TraceStep).model_input, 1e-6, `${label} step ${k} model_input`));
      expectClose(latent, trace.latent, 1e-6, `${label} latent`);
    }
  });
});

describe('modelInput', () => {
  const c: SamplerConstants = { beta0: 0.1, beta1: 20, grid: [0.002, 0.5, 1] };

  it('starts from noise_0 and re-noises z0 afterwards: x = alpha z0 + sigma noise', () => {
    const [s0, s1] = samplerSteps(c, 2);
    const noise = Float64Array.of(1, -2);
    expect(Array.from(modelInput(s0!, null, noise))).toEqual([1, -2]);
    const z0 = Float64Array.of(0.5, 0.25);
    const x = modelInput(s1!, z0, noise);
    expect(x[0]).toBeCloseTo(s1!.alpha * 0.5 + s1!.sigma * 1, 15);
    expect(x[1]).toBeCloseTo(s1!.alpha * 0.25 - s1!.sigma * 2, 15);
  });

  it('rejects noise that does not split into nfe equal parts', async () => {
    await expect(sample(c, 2, new Float64Array(3), async (x) => x)).rejects.toThrow(/not nfe \(2\) times the latent size/);
  });

});
