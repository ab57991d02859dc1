/**
 * web/src/text/understanding.ts against Python's mlct.inference.understanding: for every prompt in
 * tests/vectors/understanding.json (python -m mlct_export.make_vectors) the shipped manifest's
 * label table, decoded here, must give the same nearest actions, style, pair and known flag,
 * similarities within 1e-5 and the very same conditioning; plus the float16 decoding and a
 * damaged entry's one-line error.
 */
import { createHash } from 'node:crypto';
import { join } from 'node:path';
import { describe, expect, it } from 'vitest';
import { ManifestError, validateManifest, type Manifest } from '../../web/src/manifest';
import { decodeFloat16, halfToFloat, humanLabel, labelTable, understand, type UnderstandingEntry } from '../../web/src/text/understanding';
import { MODELS_DIR, missingReason, modelsPresent, readJson, VECTORS_DIR, vectorsPresent } from './helpers/files';

interface Case {
  prompt: string;
  embedding: number[];
  actions: [string, number][];
  style: [string, number];
  group: number;
  similarity: number;
  known: boolean;
  own?: boolean;
  conditioning: number[];
}

const SIMILARITY = 1e-5;

function base64Of(bytes: number[]): string {
  return btoa(String.fromCharCode(...bytes));
}

describe('float16 rows', () => {
  it('decodes little-endian float16 exactly: normals, subnormals, zero, sign, infinity', () => {
    // 1.0 = 0x3c00, -2.0 = 0xc000, 0.333251953125 = 0x3555, smallest subnormal 0x0001, 65504 = 0x7bff
    const base64 = base64Of([0x00, 0x3c, 0x00, 0xc0, 0x55, 0x35, 0x01, 0x00, 0xff, 0x7b, 0x00, 0x80, 0x00, 0x7c]);
    expect(Array.from(decodeFloat16(base64))).toEqual([1, -2, 0.333251953125, 2 ** -24, 65504, -0, Infinity]);
    expect(Number.isNaN(halfToFloat(0x7e00))).toBe(true);
  });

  it('refuses an odd byte count', () => {
    expect(() => decodeFloat16(btoa('abc'))).toThrow(/3 bytes is not a whole number of float16 values/);
  });
});

/** A 2-action, 3-pair toy table with rows along the axes. */
function toyEntry(): UnderstandingEntry {
  const half = (values: number[]): string => {
    const bits = values.map((v) => (v === 1 ? 0x3c00 : v === 0.5 ? 0x3800 : 0));
    return base64Of(bits.flatMap((b) => [b & 0xff, b >> 8]));
  };
  const eye = (i: number, d = 4) => Array.from({ length: d }, (_, k) => (k === i ? 1 : 0));
  return {
    actions: ['walk', 'wave-right-hand'],
    action_prototypes: { shape: [2, 4], float16_base64: half([...eye(0), ...eye(1)]) },
    groups: [
      { action: 'walk', style: 'happy', example_caption: 'a happy walk' },
      { action: 'walk', style: 'normal', example_caption: 'a walk' },
      { action: 'wave-right-hand', style: 'normal', example_caption: 'a wave' },
    ],
    group_prototypes: { shape: [3, 4], float16_base64: half([...eye(2), ...eye(0), ...eye(1)]) },
    anchors: { shape: [3, 4], float16_base64: half([0.5, 0, 0.5, 0, ...eye(0), ...eye(1)]) },
    style_margin: 0,
    known_from: 0.5,
  };
}

describe('understand on a toy table', () => {
  it('takes the nearest action, then its nearest style, and that pair\'s anchor', () => {
    const table = labelTable(toyEntry());
    const u = understand([1, 0, 1.2, 0], table);
    const norm = Math.hypot(1, 1.2);
    expect(u.actions.map((a) => a.label)).toEqual(['walk', 'wave-right-hand']);
    expect(u.actions[0]?.similarity).toBeCloseTo(1 / norm, 12);
    expect(u.style.label).toBe('happy');
    expect(u.style.similarity).toBeCloseTo(1.2 / norm, 12);
    expect(u.group).toBe(0);
    expect(Array.from(u.conditioning)).toEqual([0.5, 0, 0.5, 0]);
    expect(u.known).toBe(true);
  });

  it('keeps "normal" unless another style beats it by the margin', () => {
    // happy beats normal by (1.2 - 1) / hypot(1, 1.2) = 0.128
    expect(understand([1, 0, 1.2, 0], labelTable({ ...toyEntry(), style_margin: 0.12 })).style.label).toBe('happy');
    const u = understand([1, 0, 1.2, 0], labelTable({ ...toyEntry(), style_margin: 0.13 }));
    expect(u.style.label).toBe('normal');
    expect(u.group).toBe(1);
  });

  it('says a prompt far from every pair is not known', () => {
    const u = understand([0, 0, 0, 1], labelTable(toyEntry()));
    expect(u.known).toBe(false);
    expect(u.similarity).toBe(0);
  });

  it('ranks actions by the classifier when the table has one, similarities still cosines', () => {
    // the classifier weighs the 4th axis towards waving: [1, 0, 1.2, 0.9] is nearer walk, but waves
    const withClassifier = { ...toyEntry(), action_classifier: { weights: { shape: [2, 4], float16_base64: base64Of([0, 0x3c, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0x3c]) }, bias: [0, 0.5] } };
    const table = labelTable(withClassifier);
    const u = understand([1, 0, 1.2, 0.9], table);
    const norm = Math.hypot(1, 1.2, 0.9);
    // logits: walk 1 / norm = 0.56, wave 0.9 / norm + 0.5 = 0.95
    expect(u.actions.map((a) => a.label)).toEqual(['wave-right-hand', 'walk']);
    expect(u.actions[0]?.similarity).toBeCloseTo(0, 12);
    expect(u.actions[1]?.similarity).toBeCloseTo(1 / norm, 12);
    expect(u.group).toBe(2);
    // without the bias walk wins again (0.56 against 0.45)
    const noBias = labelTable({ ...withClassifier, action_classifier: { ...withClassifier.action_classifier, bias: [0, 0] } });
    expect(understand([1, 0, 1.2, 0.9], noBias).actions[0]?.label).toBe('walk');
  });

  it('refuses a damaged classifier in one line', () => {
    const bad = { ...toyEntry(), action_classifier: { weights: toyEntry().action_prototypes, bias: [0] } };
    expect(() => labelTable(bad)).toThrow(/^understanding entry is damaged \(action_classifier\.bias must be 2 numbers\): re-run `mlct label-table`$/);
    const short = { ...toyEntry(), action_classifier: { weights: { shape: [1, 4], float16_base64: base64Of([0, 0, 0, 0, 0, 0, 0, 0]) }, bias: [0, 0] } };
    expect(() => labelTable(short)).toThrow(/action_classifier\.weights has 1 rows for 2 labels/);
  });

  it('picks the style by the pair classifier below own_from, the nearest pair at or above it', () => {
    // the pair classifier reads the 4th axis as (walk, normal); [1, 0, 1.2, 0.9] is nearest (walk, happy)
    const weights = { shape: [3, 4], float16_base64: base64Of([0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0x3c, 0, 0, 0, 0, 0, 0, 0, 0]) };
    const withPairs = { ...toyEntry(), pair_classifier: { weights, bias: [0.4, 0, 0] } };
    const q = [1, 0, 1.2, 0.9];
    const norm = Math.hypot(1, 1.2, 0.9);
    expect(understand(q, labelTable(toyEntry())).group).toBe(0);
    // logits: (walk, happy) 0.4, (walk, normal) 0.9 / norm = 0.499
    const u = understand(q, labelTable(withPairs));
    expect(u.group).toBe(1);
    expect(u.style.label).toBe('normal');
    expect(u.similarity).toBeCloseTo(1 / norm, 12);
    expect(u.actions.map((a) => a.label)).toEqual(['walk', 'wave-right-hand']);
    expect(Array.from(u.conditioning)).toEqual([1, 0, 0, 0]);
    // a larger bias for (walk, happy) wins it back; the wave pair is never a walk's style
    expect(understand(q, labelTable({ ...withPairs, pair_classifier: { weights, bias: [0.6, 0, 9] } })).group).toBe(0);
    // worded like a training caption (nearest pair at own_from or above): that pair, own embedding
    const own = understand(q, labelTable({ ...withPairs, own_from: 1.2 / norm }));
    expect(own.own).toBe(true);
    expect(own.group).toBe(0);
    expect(Array.from(own.conditioning)).toEqual(Array.from(Float32Array.from(q)));
  });

  it('refuses a damaged pair classifier in one line', () => {
    const bad = { ...toyEntry(), pair_classifier: { weights: toyEntry().group_prototypes, bias: [0, 0] } };
    expect(() => labelTable(bad)).toThrow(/^understanding entry is damaged \(pair_classifier\.bias must be 3 numbers\): re-run `mlct label-table`$/);
  });

  it('refuses an embedding of the wrong size in one line', () => {
    expect(() => understand([1, 2, 3], labelTable(toyEntry()))).toThrow(/^embedding has 3 values; the label table expects 4$/);
  });

  it('writes labels for people', () => {
    expect(humanLabel('raise-up-both-hands')).toBe('raise up both hands');
  });
});

const have = modelsPresent() && vectorsPresent('understanding.json');
const note = have ? '' : ` (skipped: ${missingReason(modelsPresent() ? 'tests/vectors/understanding.json' : 'public/models/manifest.json')})`;

describe.skipIf(!have)(`the shipped label table against Python${note}`, () => {
  const manifest = (have ? validateManifest(readJson(join(MODELS_DIR, 'manifest.json'))) : null) as Manifest;
  const vector = (have ? readJson(join(VECTORS_DIR, 'understanding.json')) : null) as { meta: { table_sha256: string }; cases: Case[] };

  it('the vectors were written from this manifest\'s table', () => {
    const entry = manifest.understanding as UnderstandingEntry;
    const parts = [entry.action_prototypes, entry.group_prototypes, entry.anchors].map((r) => r.float16_base64);
    // Python writes repr(float): the same shortest round-trip form as String(number) for these values
    const repr = (v: number) => (Number.isInteger(v) ? v.toFixed(1) : String(v));
    parts.push(repr(entry.style_margin), repr(entry.known_from));
    if (entry.own_from !== undefined) parts.push(repr(entry.own_from));
    for (const clf of [entry.action_classifier, entry.pair_classifier]) if (clf) parts.push(clf.weights.float16_base64, ...clf.bias.map(repr));
    const sha = createHash('sha256').update(parts.join('\n')).digest('hex');
    expect(sha, 'tests/vectors/understanding.json is stale: re-run python -m mlct_export.make_vectors').toBe(vector.meta.table_sha256);
  });

  it('makes of every prompt what Python made of it', () => {
    const table = labelTable(manifest.understanding as UnderstandingEntry, manifest.text.embedding_dim);
    expect(vector.cases.length).toBeGreaterThanOrEqual(24);
    for (const c of vector.cases) {
      const u = understand(Float32Array.from(c.embedding), table);
      const label = `"${c.prompt}"`;
      expect(u.actions.map((a) => a.label), `${label} nearest actions`).toEqual(c.actions.map(([a]) => a));
      u.actions.forEach((a, i) => expect(Math.abs(a.similarity - (c.actions[i] as [string, number])[1]), `${label} action ${i} similarity`).toBeLessThanOrEqual(SIMILARITY));
      expect(u.style.label, `${label} style`).toBe(c.style[0]);
      expect(Math.abs(u.style.similarity - c.style[1]), `${label} style similarity`).toBeLessThanOrEqual(SIMILARITY);
      expect(u.group, `${label} pair`).toBe(c.group);
      expect(u.known, `${label} known`).toBe(c.known);
      expect(u.own, `${label} own`).toBe(c.own ?? false);
      expect(Array.from(u.conditioning), `${label} conditioning`).toEqual(Array.from(Float32Array.from(c.conditioning)));
    }
    // the set covers both sides of known_from
    expect(vector.cases.some((c) => c.known) && vector.cases.some((c) => !c.known)).toBe(true);
    // and both sides of own_from when the table has one: the prompt's own embedding, or the anchor
    if ((manifest.understanding as UnderstandingEntry).own_from !== undefined) {
      expect(vector.cases.some((c) => c.own) && vector.cases.some((c) => c.known && !c.own)).toBe(true);
    }
  });

  it('a damaged entry fails validation with one line naming it', () => {
    const json = readJson(join(MODELS_DIR, 'manifest.json')) as Record<string, unknown> & { understanding: Record<string, unknown> };
    const anchors = json.understanding.anchors as { shape: number[]; float16_base64: string };
    const damaged = { ...json, understanding: { ...json.understanding, anchors: { ...anchors, float16_base64: anchors.float16_base64.slice(0, 400) } } };
    let error: unknown;
    try {
      validateManifest(damaged);
    } catch (e) {
      error = e;
    }
    expect(error).toBeInstanceOf(ManifestError);
    const problems = (error as ManifestError).problems;
    expect(problems).toHaveLength(1);
    expect(problems[0]).toMatch(/^understanding entry is damaged \(anchors: \d+ values where the shape \[\d+, 384\] needs \d+\): re-run `mlct label-table`$/);
    const wrongDim = { ...json, text: { ...(json.text as object), embedding_dim: 512 } };
    expect(() => validateManifest(wrongDim)).toThrow(/understanding entry is damaged \(action_prototypes rows have 384 values, the text embedding 512\)/);
  });
});
