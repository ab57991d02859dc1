/**
 * The web form of a model (export/mlct_export/web_graph.py; manifest `models.<key>.web_graph`):
 * onnxruntime's graph optimisation done once at export, its large weights kept out of the file as
 * external data. This module rebuilds that external buffer from the model file the page already
 * downloaded and verified, by the manifest's recipe: each tensor a copy of a byte range of the
 * model file, or an int8 range times its scales (numpy broadcasting) in float32, the same numbers
 * as onnxruntime's constant folding (so the session's outputs are bit-identical). Pure: no I/O.
 */
import type { AssetSpec } from '../assets';

/** One tensor of the external buffer, at `offset` bytes. */
export type WebGraphTensor =
  | { readonly offset: number; readonly copy: readonly [number, number] }
  | {
      readonly offset: number;
      readonly values: number;
      readonly shape: readonly number[];
      readonly scales: number;
      readonly scale_shape: readonly number[];
    };

/** The graph file itself is an asset like the model files (downloaded, verified, cached). */
export interface WebGraphEntry extends AssetSpec {
  /** The name the graph gives its external data (never a file on the server). */
  readonly weights: string;
  readonly weights_bytes: number;
  readonly weights_sha256: string;
  /** Input dimensions pinned when the graph was optimised; the session must pin them too. */
  readonly fixed_dimensions: Readonly<Record<string, number>>;
  readonly tensors: readonly WebGraphTensor[];
}

const product = (dims: readonly number[]): number => dims.reduce((a, b) => a * b, 1);

/** The external buffer of `entry` from the bytes of its model file; throws one line on a bad recipe. */
export function externalWeights(source: Uint8Array, entry: WebGraphEntry): Uint8Array {
  const out = new Uint8Array(entry.weights_bytes);
  const bad = (i: number, why: string): Error => new Error(`${entry.file}: tensor ${i} of its recipe ${why}; re-export the models`);
  const range = (i: number, at: number, size: number, what: string): void => {
    if (!Number.isInteger(at) || at < 0 || at + size > source.length) throw bad(i, `reads ${what} outside the model file (${at} + ${size} of ${source.length} bytes)`);
  };
  entry.tensors.forEach((t, i) => {
    if ('copy' in t) {
      const [at, size] = t.copy;
      range(i, at, size, 'bytes');
      if (t.offset < 0 || t.offset + size > out.length) throw bad(i, 'writes outside the external buffer');
      out.set(source.subarray(at, at + size), t.offset);
      return;
    }
    const count = product(t.shape);
    if (t.scale_shape.length !== t.shape.length || t.scale_shape.some((d, k) => d !== 1 && d !== t.shape[k])) {
      throw bad(i, `has scales of shape [${t.scale_shape.join(', ')}] that do not broadcast to [${t.shape.join(', ')}]`);
    }
    range(i, t.values, count, 'values');
    range(i, t.scales, product(t.scale_shape) * 4, 'scales');
    if (t.offset < 0 || t.offset % 4 !== 0 || t.offset + count * 4 > out.length) throw bad(i, 'writes outside the external buffer');
    const q = new Int8Array(source.buffer, source.byteOffset + t.values, count);
    // The model file need not align them: a copy gives the scales a float32 view.
    const s = new Float32Array(source.slice(t.scales, t.scales + product(t.scale_shape) * 4).buffer);
    dequantize(q, t.shape, s, t.scale_shape, new Float32Array(out.buffer, t.offset, count));
  });
  return out;
}

/** target[i] = q[i] * s[broadcast index of i], row-major, innermost dimension in one loop. */
function dequantize(q: Int8Array, shape: readonly number[], s: Float32Array, scaleShape: readonly number[], target: Float32Array): void {
  const rank = shape.length;
  const inner = rank === 0 ? 1 : (shape[rank - 1] as number);
  const innerStride = rank === 0 || scaleShape[rank - 1] === 1 ? 0 : 1;
  // Stride of each outer dimension in the scales (0 where they broadcast).
  const strides = new Array<number>(rank).fill(0);
  for (let k = rank - 2, step = scaleShape[rank - 1] ?? 1; k >= 0; k--) {
    strides[k] = scaleShape[k] === 1 ? 0 : step;
    step *= scaleShape[k] as number;
  }
  const index = new Array<number>(Math.max(rank - 1, 0)).fill(0);
  for (let row = 0, base = 0; row * inner < q.length; row++) {
    let sBase = 0;
    for (let k = 0; k < rank - 1; k++) sBase += (index[k] as number) * (strides[k] as number);
    for (let j = 0; j < inner; j++) target[base + j] = (q[base + j] as number) * (s[sBase + j * innerStride] as number);
    base += inner;
    for (let k = rank - 2; k >= 0; k--) {
      index[k] = (index[k] as number) + 1;
      if ((index[k] as number) < (shape[k] as number)) break;
      index[k] = 0;
    }
  }
}
