/**
 * web/src/text/plan.ts against Python's mlct.inference.plan: every plan in tests/vectors/plan.json
 * (python -m mlct_export.plan_vectors: the plan sets, the single-action sets, edge cases) must come
 * out the same from the shipped lexicon, which the manifest lists with its sha256.
 */
import { createHash } from 'node:crypto';
import { readFileSync } from 'node:fs';
import { join } from 'node:path';
import { describe, expect, it } from 'vitest';
import { ManifestError, validateManifest } from '../../web/src/manifest';
import { lexiconOf, plan, tokens, type Plan, type PlanLexiconFile } from '../../web/src/text/plan';
import { MODELS_DIR, readJson, VECTORS_DIR } from './helpers/files';

const manifest = readJson(join(MODELS_DIR, 'manifest.json')) as { plan: { file: string; bytes: number; sha256: string } };
const bytes = readFileSync(join(MODELS_DIR, manifest.plan.file));
const lexicon = lexiconOf(JSON.parse(bytes.toString('utf8')) as PlanLexiconFile);
const vectors = readJson(join(VECTORS_DIR, 'plan.json')) as { meta: { lexicon_sha256: string }; plans: Plan[] };

describe('plan lexicon', () => {
  it('is the file the manifest lists, byte for byte, and the one the vectors were made with', () => {
    expect(bytes.length).toBe(manifest.plan.bytes);
    expect(createHash('sha256').update(bytes).digest('hex')).toBe(manifest.plan.sha256);
    expect(vectors.meta.lexicon_sha256).toBe(manifest.plan.sha256);
  });

  it('is checked by the manifest validator: the shipped entry passes, a damaged one is named', () => {
    expect(() => validateManifest(manifest)).not.toThrow();
    const damaged = { ...(manifest as object), plan: { file: '../plan.json', bytes: 0, sha256: 'abc' } };
    let problems: readonly string[] = [];
    try {
      validateManifest(damaged);
    } catch (error) {
      problems = error instanceof ManifestError ? error.problems : [];
    }
    expect(problems).toEqual([
      'plan.file must be a plain file name beside manifest.json, got "../plan.json"',
      expect.stringMatching(/^plan\.bytes /),
      'plan.sha256 must be 64 lower-case hex digits, got "abc"',
    ]);
  });

  it('refuses a lexicon of another format with a one-line error', () => {
    expect(() => lexiconOf({ format: 2 } as unknown as PlanLexiconFile)).toThrow(/format 2, expected 1: re-run `mlct plan --rebuild-lexicon`/);
  });
});

describe('plan', () => {
  it('replays every Python plan exactly', () => {
    expect(vectors.plans.length).toBeGreaterThan(600);
    const differ = vectors.plans.filter((want) => JSON.stringify(plan(want.prompt, lexicon)) !== JSON.stringify(want));
    expect(differ.map((p) => p.prompt)).toEqual([]);
    for (const want of vectors.plans.slice(0, 50)) expect(plan(want.prompt, lexicon)).toEqual(want);
  });

  it('splits a sequence and layers a gesture on a locomotion', () => {
    const p = plan('a person walks forward, then waves the left hand while running', lexicon);
    expect(p.segments.map((s) => [s.action, s.layer, s.start])).toEqual([
      ['walk', 'whole', 0],
      ['run', 'whole', p.segments[0]!.seconds],
      ['wave-left-hand', 'left_arm', p.segments[0]!.seconds],
    ]);
    expect(p.segments[2]!.seconds).toBe(p.segments[1]!.seconds);
  });

  it('names what it cannot do and offers the nearest action', () => {
    const p = plan('a person walks forward and then does a cartwheel', lexicon);
    expect(p.unknown).toEqual(['cartwheel']);
    expect(p.segments.map((s) => s.known)).toEqual([true, false]);
    expect(p.segments[1]!.action).toBe('dance-short');
  });

  it('takes asked seconds and keeps the total within 60 s', () => {
    expect(plan('walk for 3 seconds then run for 2.5 s', lexicon).segments.map((s) => s.seconds)).toEqual([3, 2.5]);
    const long = plan('kick 20 times', lexicon);
    expect(long.segments.length).toBe(10);
    expect(long.seconds).toBeLessThanOrEqual(60);
  });

  it('reads words the way Python does', () => {
    expect(tokens("A person’s 3s walk, then WAVE!")).toEqual(['a', 'person', '3', 's', 'walk', ',', 'then', 'wave', '!']);
  });
});
