/** The page's pure helpers: seed rule, time estimate, footer sentence, download names, thread notice. */
import { describe, expect, it } from 'vitest';
import { threadPlan } from '../../web/src/runtime/session';
import { parseSeed } from '../../web/src/ui/controls';
import { fileStem, type ShownMotion } from '../../web/src/ui/downloads';
import { sentence } from '../../web/src/ui/footer';
import { RATE_WINDOW_MS, recentRate, timeLeft } from '../../web/src/ui/loadProgress';

const SEED = { min: 0, max: 4294967295, default: 0 };

describe('seed', () => {
  it.each([['0', 0], ['42', 42], [' 7 ', 7], ['4294967295', 4294967295], ['007', 7]])('accepts "%s"', (text, seed) => {
    expect(parseSeed(text, SEED)).toEqual({ seed });
  });

  it.each(['abc', '-5', '1e20', '4294967296', '12.5', '', '+3', '0x10', '1'.repeat(30)])('refuses "%s", quoting it', (text) => {
    const result = parseSeed(text, SEED);
    expect('problem' in result).toBe(true);
    const shown = text.length > 24 ? `${text.slice(0, 24)}…` : text;
    expect((result as { problem: string }).problem).toBe(
      `Seed must be a whole number from 0 to 4294967295; "${shown}" is not. Type one, or press the dice for a random seed.`,
    );
  });
});

describe('time left', () => {
  it('says nothing before a rate is known, then rounds up to seconds or minutes', () => {
    expect(timeLeft(10e6, 0)).toBeNull();
    expect(timeLeft(1e6, 3e6)).toBe('under a second left');
    expect(timeLeft(24e6, 3e6)).toBe('about 8 s left');
    expect(timeLeft(36e6, 0.1e6)).toBe('about 6 min left');
  });
});

describe('recent download rate', () => {
  /** Progress events every 100 ms at `rate` bytes/s from `start` ms for `ms`, after `bytes` already in. */
  const stream = (start: number, ms: number, rate: number, bytes = 0) =>
    Array.from({ length: ms / 100 }, (_, i) => ({ at: start + (i + 1) * 100, bytes: bytes + (rate * (i + 1)) / 10 }));

  it('is the rate of the last seconds, not the average since the first byte', () => {
    // 10 s at 4 MB/s, then 10 s at 0.4 MB/s: the average would still say 2.2 MB/s.
    const fast = stream(0, 10_000, 4e6);
    const samples = [...fast, ...stream(10_000, 10_000, 0.4e6, 40e6)];
    expect(recentRate(samples, 20_000)).toBeCloseTo(0.4e6, -3);
    expect(recentRate(fast, 10_000)).toBeCloseTo(4e6, -3);
  });

  it('falls with time when nothing arrives, and is 0 once the window holds no byte', () => {
    const samples = stream(0, 10_000, 1e6);
    expect(recentRate(samples, 10_000)).toBeCloseTo(1e6, -3);
    // 2.5 s of silence: half the window without bytes.
    expect(recentRate(samples, 12_500)).toBeLessThan(0.6e6);
    expect(recentRate(samples, 10_000 + RATE_WINDOW_MS + 1)).toBe(0);
  });

  it('is unknown (0) before a second of data', () => {
    expect(recentRate([], 5_000)).toBe(0);
    expect(recentRate(stream(0, 500, 1e6), 500)).toBe(0);
  });
});

describe('footer sentence', () => {
  it('ends with exactly one full stop', () => {
    expect(sentence('captions written from its action and style labels.')).toBe('captions written from its action and style labels.');
    expect(sentence('3,070 BVH clips')).toBe('3,070 BVH clips.');
    expect(sentence('labels.. ')).toBe('labels.');
  });
});

describe('download names', () => {
  const motion = (params: Partial<ShownMotion['params']>, unconditional = false, segments = 1): ShownMotion => ({
    joints: new Float32Array(0),
    frames: 80,
    fps: 20,
    unconditional,
    cleanup: true,
    segments,
    params: { prompt: 'A person walks, then sits!', nfe: 2, omega: 4, seconds: 4, seed: 7, ...params },
  });

  it('carry every control, so two exports of one prompt and seed never overwrite each other', () => {
    expect(fileStem(motion({}))).toBe('mlct-a-person-walks-then-sits-seed7-nfe2-w4.0-4.0s');
    expect(fileStem(motion({ nfe: 4, omega: 5.5, seconds: 9.8 }))).toBe('mlct-a-person-walks-then-sits-seed7-nfe4-w5.5-9.8s');
    expect(fileStem(motion({ prompt: '\u0000' }, true))).toBe('mlct-unconditional-seed7-nfe2-w4.0-4.0s');
    expect(fileStem(motion({ prompt: '一个人' }))).toBe('mlct-motion-seed7-nfe2-w4.0-4.0s');
  });
  it('name a timeline by its segment count, first prompt and seed, and its whole length', () => {
    expect(fileStem(motion({ seconds: 12.5 }, false, 3))).toBe('mlct-timeline3-a-person-walks-then-sits-seed7-12.5s');
  });
});

describe('thread plan without cross-origin isolation', () => {
  it('runs one thread and says why, also when one was wanted', () => {
    expect(threadPlan(2, true)).toEqual({ threads: 2, isolated: true, notices: [] });
    const [wanted2] = threadPlan(2, false).notices;
    expect(wanted2).toMatch(/^Running on one thread instead of 2: this page is not cross-origin isolated/);
    const plan = threadPlan(1, false);
    expect(plan.threads).toBe(1);
    expect(plan.notices[0]).toMatch(/^Running on one thread \(the default on this device\): this page is not cross-origin isolated.*Cross-Origin-Embedder-Policy: require-corp/);
  });
});
