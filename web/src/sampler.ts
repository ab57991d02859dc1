/**
 * Multi-step consistency sampler (Algorithm 2), a line-by-line port of
 * python/mlct/models/sampler.py as fixed by docs/CONTRACT.md ("Sampler").
 * Pure: no runtime, no page, no I/O. Every constant comes from manifest.sampler.
 * All arithmetic is float64; values are rounded to float32 only when handed to the model.
 */

/** The subset of manifest.sampler this module reads. */
export interface SamplerConstants {
  readonly beta0: number;
  readonly beta1: number;
  /** N grid times t_0..t_{N-1}, ascending, t_0 = eps, t_{N-1} = T. */
  readonly grid: readonly number[];
}

/** VP-SDE signal scale: alpha(t) = exp(-t^2 (beta1 - beta0) / 4 - t beta0 / 2). */
export function alpha(c: SamplerConstants, t: number): number {
  return Math.exp((-t * t * (c.beta1 - c.beta0)) / 4 - (t * c.beta0) / 2);
}

/** VP-SDE noise scale: sigma(t) = sqrt(1 - alpha(t)^2). */
export function sigma(c: SamplerConstants, t: number): number {
  const a = alpha(c, t);
  return Math.sqrt(1 - a * a);
}

/** numpy.round: ties go to the even neighbour (24.5 -> 24, 25.5 -> 26). */
export function roundHalfEven(x: number): number {
  const floor = Math.floor(x);
  const fraction = x - floor;
  if (fraction > 0.5) return floor + 1;
  if (fraction < 0.5) return floor;
  return floor % 2 === 0 ? floor : floor + 1;
}

/** numpy.linspace(start, stop, num) with endpoint: y[i] = i * step + start, last = stop. */
export function linspace(start: number, stop: number, num: number): number[] {
  if (num === 1) return [start];
  const step = (stop - start) / (num - 1);
  const out = Array.from({ length: num }, (_, i) => i * step + start);
  out[num - 1] = stop;
  return out;
}

/** The NFE values a caller allows: manifest.controls.nfe (its default is not read here). */
export interface NfeRange {
  readonly min: number;
  readonly max: number;
}

/**
 * Grid indices round(linspace(N - 1, 0, nfe + 1)); the model runs at the first nfe of them.
 * `range` is the caller's manifest.controls.nfe; without it, what the grid allows, [1, N - 1].
 */
export function stepIndices(gridSize: number, nfe: number, range: NfeRange = { min: 1, max: gridSize - 1 }): number[] {
  if (!Number.isInteger(nfe) || nfe < range.min || nfe > range.max) {
    throw new RangeError(`nfe must be an integer in [${range.min}, ${range.max}], got ${nfe}`);
  }
  return linspace(gridSize - 1, 0, nfe + 1).map(roundHalfEven);
}

/** One model evaluation as the sampler sees it. */
export interface SamplerStep {
  readonly k: number;
  readonly index: number;
  readonly t: number;
  readonly alpha: number;
  readonly sigma: number;
}

/** The nfe steps of a run: grid index, time and scales for k = 0..nfe-1. */
export function samplerSteps(c: SamplerConstants, nfe: number, range?: NfeRange): SamplerStep[] {
  const indices = stepIndices(c.grid.length, nfe, range);
  return indices.slice(0, nfe).map((index, k) => {
    const t = c.grid[index];
    if (t === undefined) throw new RangeError(`grid index ${index} outside grid of ${c.grid.length}`);
    return { k, index, t, alpha: alpha(c, t), sigma: sigma(c, t) };
  });
}

/**
 * The model input of step k: noise_0 at k = 0, else the re-noised estimate
 * x = alpha(t) z0 + sigma(t) noise_k (float64, length n*d).
 */
export function modelInput(step: SamplerStep, previousZ0: Float64Array | null, noiseK: Float64Array): Float64Array {
  if (step.k === 0) return Float64Array.from(noiseK);
  if (previousZ0 === null) throw new Error(`sampler step ${step.k} needs the previous step's z0`);
  if (previousZ0.length !== noiseK.length) {
    throw new RangeError(`z0 has ${previousZ0.length} values but noise has ${noiseK.length}`);
  }
  const x = new Float64Array(noiseK.length);
  for (let i = 0; i < x.length; i++) x[i] = step.alpha * (previousZ0[i] as number) + step.sigma * (noiseK[i] as number);
  return x;
}

/** Calls the consistency function S(x, t, c); the caller binds c, omega and the reference. */
export type Denoise = (sample: Float32Array, step: SamplerStep) => Promise<Float32Array>;

/**
 * Runs Algorithm 2 with exactly `nfe` denoiser calls and returns the final z0 (float64).
 * `noise` is one gaussians(seed, nfe * n * d) draw, split in order into noise_0..noise_{nfe-1}.
 * `range`: manifest.controls.nfe, as for stepIndices.
 */
export async function sample(
  c: SamplerConstants,
  nfe: number,
  noise: Float64Array,
  denoise: Denoise,
  range?: NfeRange,
): Promise<Float64Array> {
  if (noise.length === 0 || noise.length % nfe !== 0) {
    throw new RangeError(`noise length ${noise.length} is not nfe (${nfe}) times the latent size`);
  }
  const size = noise.length / nfe;
  let z0: Float64Array | null = null;
  for (const step of samplerSteps(c, nfe, range)) {
    const x = modelInput(step, z0, noise.subarray(step.k * size, (step.k + 1) * size));
    const output = await denoise(Float32Array.from(x), step);
    if (output.length !== size) {
      throw new RangeError(`denoiser returned ${output.length} values, expected ${size}`);
    }
    z0 = Float64Array.from(output);
  }
  if (z0 === null) throw new Error('sampler ran no steps');
  return z0;
}
