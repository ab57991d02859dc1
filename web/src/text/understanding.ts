/**
 * What the model understood of a prompt, and the embedding the denoiser gets for it: the
 * TypeScript twin of python/mlct/inference/understanding.py (docs/CONTRACT.md, "Label table").
 *
 * The manifest's `understanding` entry (written by `mlct label-table`) holds, in the text
 * encoder's embedding space, a unit prototype per action, one per (action, style) pair and each
 * pair's anchor: the embedding the denoiser was trained on for that pair. understand() ranks the
 * actions (by the entry's linear action classifier when it has one, else by similarity), picks the
 * best action's style (by the linear pair classifier when it has one and the prompt is not worded
 * like the training captions, else the nearest pair), and hands back that pair's anchor. Pure math, no I/O;
 * tests/web/understanding.test.ts replays Python's choices from tests/vectors/understanding.json.
 */

/** Styles named "normal" mean "no style asked for". */
export const NORMAL_STYLE = 'normal';

/** A (G, D) or (A, D) table of rows as little-endian float16, base64 (python _pack). */
export interface Float16Rows {
  readonly shape: readonly number[];
  readonly float16_base64: string;
}

/** manifest.understanding as the exporter writes it. */
export interface UnderstandingEntry {
  readonly actions: readonly string[];
  readonly action_prototypes: Float16Rows;
  readonly groups: readonly { readonly action: string; readonly style: string; readonly example_caption: string }[];
  readonly group_prototypes: Float16Rows;
  readonly anchors: Float16Rows;
  readonly style_margin: number;
  readonly known_from: number;
  /** Optional: at or above it the denoiser gets the prompt's own embedding (absent: never). */
  readonly own_from?: number;
  /** Optional: actions ranked by logits = weights (A, D) . unit embedding + bias (A). */
  readonly action_classifier?: LinearClassifierEntry;
  /** Optional: the style step's logits over the pairs = weights (G, D) . unit embedding + bias (G). */
  readonly pair_classifier?: LinearClassifierEntry;
}

/** A linear classifier on the unit embedding: float16 weight rows, biases as JSON doubles. */
export interface LinearClassifierEntry {
  readonly weights: Float16Rows;
  readonly bias: readonly number[];
}

/** The entry decoded once: rows as float32 (exactly the float16 values), row-major. */
export interface LabelTable {
  readonly dim: number;
  readonly actions: readonly string[];
  readonly actionPrototypes: Float32Array;
  readonly groups: readonly { readonly action: string; readonly style: string; readonly exampleCaption: string }[];
  readonly groupPrototypes: Float32Array;
  readonly anchors: Float32Array;
  readonly styleMargin: number;
  readonly knownFrom: number;
  readonly ownFrom: number;
  /** (A, D) row-major and (A): the action classifier, or null (actions by similarity). */
  readonly actionWeights: Float32Array | null;
  readonly actionBias: Float64Array | null;
  /** (G, D) row-major and (G): the pair classifier of the style step, or null (nearest pair). */
  readonly pairWeights: Float32Array | null;
  readonly pairBias: Float64Array | null;
}

export interface Scored<T extends string = string> {
  readonly label: T;
  /** Cosine similarity of the prompt's embedding to the prototype (also when a classifier ranks). */
  readonly similarity: number;
}

/** What the page shows; sent by the worker with every result (no arrays). */
export interface UnderstoodAs {
  /** The best-ranked actions, best first. */
  readonly actions: readonly Scored[];
  /** The chosen style of the best action, with its pair's similarity. */
  readonly style: Scored;
  /** Index of the chosen (action, style) pair in the table. */
  readonly group: number;
  /** The chosen pair's similarity: how familiar the prompt is. */
  readonly similarity: number;
  /** similarity >= the table's known_from. */
  readonly known: boolean;
  /** similarity >= the table's own_from: the prompt is worded like the training captions and the
   * denoiser gets its own embedding instead of the anchor. */
  readonly own: boolean;
}

export interface Understanding extends UnderstoodAs {
  /** (1, D) float32: what the cluster model and the denoiser get (the anchor unless own). */
  readonly conditioning: Float32Array;
}

/** One float16 (as its 16 bits) to a number, exactly. */
export function halfToFloat(bits: number): number {
  const sign = bits & 0x8000 ? -1 : 1;
  const exponent = (bits >> 10) & 0x1f;
  const fraction = bits & 0x3ff;
  if (exponent === 0) return sign * fraction * 2 ** -24;
  if (exponent === 0x1f) return fraction === 0 ? sign * Infinity : Number.NaN;
  return sign * (1 + fraction / 1024) * 2 ** (exponent - 15);
}

/** Every float16 bit pattern's value, built on first use (65,536 entries, 256 kB). */
let halfTable: Float32Array | null = null;

/** Little-endian float16 values from base64, as float32 (every float16 is a float32). */
export function decodeFloat16(base64: string): Float32Array {
  const binary = atob(base64);
  if (binary.length % 2 !== 0) throw new Error(`${binary.length} bytes is not a whole number of float16 values`);
  if (!halfTable) {
    halfTable = new Float32Array(65536);
    for (let bits = 0; bits < 65536; bits++) halfTable[bits] = halfToFloat(bits);
  }
  const out = new Float32Array(binary.length / 2);
  for (let i = 0; i < out.length; i++) out[i] = halfTable[binary.charCodeAt(2 * i) | (binary.charCodeAt(2 * i + 1) << 8)] as number;
  return out;
}

/** One table's rows checked (and decoded unless `decode` is false: the validator only counts bytes). */
function rows(blob: Float16Rows | undefined, name: string, count: number, dim: number | null, decode: boolean): { data: Float32Array; dim: number } {
  if (typeof blob !== 'object' || blob === null) throw new Error(`${name} is missing`);
  const shape = blob.shape;
  if (!Array.isArray(shape) || shape.length !== 2 || !shape.every((n) => Number.isInteger(n) && n > 0)) throw new Error(`${name}.shape must be [rows, dim]`);
  const [r, d] = shape as [number, number];
  if (r !== count) throw new Error(`${name} has ${r} rows for ${count} labels`);
  if (dim !== null && d !== dim) throw new Error(`${name} rows have ${d} values, the text embedding ${dim}`);
  if (typeof blob.float16_base64 !== 'string') throw new Error(`${name}.float16_base64 must be a string`);
  let bytes: number;
  try {
    bytes = atob(blob.float16_base64).length;
  } catch {
    throw new Error(`${name}.float16_base64 is not base64`);
  }
  if (bytes !== 2 * r * d) throw new Error(`${name}: ${bytes / 2} values where the shape [${r}, ${d}] needs ${r * d}`);
  return { data: decode ? decodeFloat16(blob.float16_base64) : new Float32Array(0), dim: d };
}

/**
 * The manifest's entry decoded; throws one line naming what is damaged. embeddingDim: the text
 * encoder's (manifest.text.embedding_dim), which every row must match.
 */
export function labelTable(entry: UnderstandingEntry, embeddingDim: number | null = null, decode = true): LabelTable {
  try {
    if (typeof entry !== 'object' || entry === null) throw new Error('it must be an object');
    const { actions, groups } = entry;
    if (!Array.isArray(actions) || !actions.every((a) => typeof a === 'string')) throw new Error('actions must be a list of names');
    if (!Array.isArray(groups)) throw new Error('groups must be a list');
    groups.forEach((g, i) => {
      if (typeof g?.action !== 'string' || typeof g.style !== 'string' || typeof g.example_caption !== 'string') {
        throw new Error(`groups[${i}] needs action, style and example_caption strings`);
      }
      if (!actions.includes(g.action)) throw new Error(`groups[${i}] names the unknown action "${g.action}"`);
    });
    const action = rows(entry.action_prototypes, 'action_prototypes', actions.length, embeddingDim, decode);
    const group = rows(entry.group_prototypes, 'group_prototypes', groups.length, action.dim, decode);
    const anchors = rows(entry.anchors, 'anchors', groups.length, action.dim, decode);
    for (const key of ['style_margin', 'known_from'] as const) {
      if (typeof entry[key] !== 'number' || !Number.isFinite(entry[key])) throw new Error(`${key} must be a number`);
    }
    if (entry.own_from !== undefined && (typeof entry.own_from !== 'number' || !Number.isFinite(entry.own_from))) {
      throw new Error('own_from must be a number');
    }
    const classifier = linearClassifier(entry.action_classifier, 'action_classifier', actions.length, action.dim, decode);
    const pairs = linearClassifier(entry.pair_classifier, 'pair_classifier', groups.length, action.dim, decode);
    return {
      dim: action.dim,
      actions: [...actions],
      actionPrototypes: action.data,
      groups: groups.map((g) => ({ action: g.action, style: g.style, exampleCaption: g.example_caption })),
      groupPrototypes: group.data,
      anchors: anchors.data,
      styleMargin: entry.style_margin,
      knownFrom: entry.known_from,
      ownFrom: entry.own_from ?? Number.POSITIVE_INFINITY,
      actionWeights: classifier?.weights ?? null,
      actionBias: classifier?.bias ?? null,
      pairWeights: pairs?.weights ?? null,
      pairBias: pairs?.bias ?? null,
    };
  } catch (error) {
    const why = error instanceof Error ? error.message : String(error);
    throw new Error(`understanding entry is damaged (${why}): re-run \`mlct label-table\``);
  }
}

/** An optional classifier (action_classifier, pair_classifier) checked (and decoded unless `decode` is false). */
function linearClassifier(
  entry: LinearClassifierEntry | undefined,
  name: string,
  count: number,
  dim: number,
  decode: boolean,
): { weights: Float32Array; bias: Float64Array } | null {
  if (entry === undefined) return null;
  if (typeof entry !== 'object' || entry === null) throw new Error(`${name} must be an object`);
  const weights = rows(entry.weights, `${name}.weights`, count, dim, decode);
  const bias = entry.bias;
  if (!Array.isArray(bias) || bias.length !== count || !bias.every((b) => typeof b === 'number' && Number.isFinite(b))) {
    throw new Error(`${name}.bias must be ${count} numbers`);
  }
  return { weights: weights.data, bias: Float64Array.from(bias) };
}

/**
 * manifest.understanding's problems for the manifest validator: [] when absent or sound. It checks
 * every field and byte count but converts no float16 (the page's main thread never needs the rows).
 */
export function understandingProblems(root: Record<string, unknown>, embeddingDim: unknown): string[] {
  if (!('understanding' in root)) return [];
  try {
    labelTable(root.understanding as UnderstandingEntry, typeof embeddingDim === 'number' ? embeddingDim : null, false);
    return [];
  } catch (error) {
    return [error instanceof Error ? error.message : String(error)];
  }
}

/** Cosine similarity of each row to the unit query, in float64 (as numpy does). */
function similarities(table: Float32Array, dim: number, q: Float64Array): Float64Array {
  const out = new Float64Array(table.length / dim);
  for (let r = 0; r < out.length; r++) {
    let dot = 0;
    const base = r * dim;
    for (let k = 0; k < dim; k++) dot += (table[base + k] as number) * (q[k] as number);
    out[r] = dot;
  }
  return out;
}

/** A linear classifier's logits weights . q + bias, in float64 (as Python's action_logits / pair_logits). */
function logits(weights: Float32Array, bias: Float64Array, dim: number, q: Float64Array): Float64Array {
  return similarities(weights, dim, q).map((v, i) => v + (bias[i] as number));
}

/**
 * embedding: (D,) from the shipped text encoder (or the manifest's precomputed table). The
 * same steps as Python's understand(): actions ranked by the classifier's logits (or by cosine
 * without one), then among the best action's pairs the nearest, "normal" unless another style
 * beats it by style_margin; below own_from, the pair classifier's best of those pairs instead.
 */
export function understand(embedding: ArrayLike<number>, table: LabelTable, top = 3): Understanding {
  const dim = table.dim;
  if (embedding.length !== dim) throw new Error(`embedding has ${embedding.length} values; the label table expects ${dim}`);
  let norm = 0;
  for (let k = 0; k < dim; k++) norm += (embedding[k] as number) ** 2;
  const scale = 1 / Math.max(Math.sqrt(norm), 1e-12);
  const q = Float64Array.from({ length: dim }, (_, k) => (embedding[k] as number) * scale);
  const actionSims = similarities(table.actionPrototypes, dim, q);
  const { actionWeights, actionBias } = table;
  const scores = actionWeights && actionBias ? logits(actionWeights, actionBias, dim, q) : actionSims;
  // best first; ties keep the table's order (numpy's stable argsort)
  const order = Array.from(scores.keys()).sort((a, b) => (scores[b] as number) - (scores[a] as number) || a - b);
  const actions = order.slice(0, top).map((i) => ({ label: table.actions[i] as string, similarity: actionSims[i] as number }));
  const best = actions[0]?.label;
  const groupSims = similarities(table.groupPrototypes, dim, q);
  const candidates: number[] = [];
  let chosen = -1;
  let normal = -1;
  table.groups.forEach((g, i) => {
    if (g.action !== best) return;
    candidates.push(i);
    if (chosen < 0 || (groupSims[i] as number) > (groupSims[chosen] as number)) chosen = i;
    if (normal < 0 && g.style === NORMAL_STYLE) normal = i;
  });
  if (chosen < 0) throw new Error(`label table: the action "${String(best)}" has no (action, style) pair`);
  if (normal >= 0 && (groupSims[chosen] as number) - (groupSims[normal] as number) < table.styleMargin) chosen = normal;
  // worded like a training caption: that caption's pair, and the prompt's own embedding
  const own = (groupSims[chosen] as number) >= table.ownFrom;
  const { pairWeights, pairBias } = table;
  if (!own && pairWeights && pairBias) {
    const pairLogits = logits(pairWeights, pairBias, dim, q);
    // the highest logit; ties keep the table's order, as Python's max over (logit, -index)
    chosen = candidates.reduce((a, b) => ((pairLogits[b] as number) > (pairLogits[a] as number) ? b : a));
  }
  const similarity = groupSims[chosen] as number;
  return {
    actions,
    style: { label: (table.groups[chosen] as { style: string }).style, similarity },
    group: chosen,
    similarity,
    known: similarity >= table.knownFrom,
    own,
    conditioning: own ? Float32Array.from(embedding) : table.anchors.slice(chosen * dim, (chosen + 1) * dim),
  };
}

/** The part of an Understanding the page shows (structured-clone friendly, no arrays). */
export function understoodAs(u: Understanding): UnderstoodAs {
  return { actions: u.actions, style: u.style, group: u.group, similarity: u.similarity, known: u.known, own: u.own };
}

/** "raise-up-both-hands" -> "raise up both hands": a label as the page writes it. */
export function humanLabel(label: string): string {
  return label.replace(/[-_]+/g, ' ').trim();
}

/** The table per manifest entry, decoded once. */
const decoded = new WeakMap<object, LabelTable>();
export function labelTableOf(entry: UnderstandingEntry | undefined, embeddingDim: number | null = null): LabelTable | null {
  if (!entry) return null;
  let table = decoded.get(entry);
  if (!table) decoded.set(entry, (table = labelTable(entry, embeddingDim)));
  return table;
}
