/** The page URL as the state of a link: controls, timeline and clean-up read back as written. */
import { readFileSync } from 'node:fs';
import { join } from 'node:path';
import { describe, expect, it } from 'vitest';
import type { Manifest } from '../../web/src/manifest';
import { readPageState, writePageState } from '../../web/src/ui/pageState';

const manifest = JSON.parse(readFileSync(join(__dirname, '../../public/models/manifest.json'), 'utf8')) as Manifest;
const c = manifest.controls;
const single = { prompt: 'a person waves & bows?', nfe: 3, omega: 2.5, seconds: 4.2, seed: 4000000000 };
const timeline = [
  { prompt: 'a person walks forward', seconds: 3, seed: 1, nfe: 2, omega: 4 },
  { prompt: 'then « turns » | back', seconds: 1.5, seed: 0, nfe: 1, omega: 0 },
];

describe('page state in the URL', () => {
  it('reads back what it wrote, and keeps the runtime settings beside it', () => {
    const search = writePageState('?threads=2&backend=wasm', { single, timeline, cleanup: false, showTimeline: true });
    const params = new URLSearchParams(search);
    expect(params.get('threads')).toBe('2');
    expect(params.get('backend')).toBe('wasm');
    expect(readPageState(search, c)).toEqual({ single, timeline, cleanup: false, showTimeline: true, problem: null });
    const singleShown = writePageState(search, { single, timeline, cleanup: true, showTimeline: false });
    expect(readPageState(singleShown, c)).toEqual({ single, timeline, cleanup: true, showTimeline: false, problem: null });
  });

  it('leaves the clean-up on and the timeline out by default', () => {
    const search = writePageState('', { single, timeline: [], cleanup: true, showTimeline: true });
    expect(search).not.toMatch(/cleanup|timeline|show/);
    expect(readPageState(search, c)).toEqual({ single, timeline: [], cleanup: true, showTimeline: false, problem: null });
    expect(readPageState('', c)).toEqual({ single: null, timeline: [], cleanup: true, showTimeline: false, problem: null });
  });

  it('uses the defaults for controls a link leaves out', () => {
    const state = readPageState('?prompt=jump', c);
    expect(state.single).toEqual({ prompt: 'jump', nfe: c.nfe.default, omega: c.omega.default, seconds: c.seconds.default, seed: c.seed.default });
  });

  it('drops what is out of range or unreadable, and says what', () => {
    expect(readPageState('?prompt=x&nfe=99', c)).toMatchObject({ single: null, problem: "The link's nfe is out of range; the page's defaults are used." });
    const bad = (items: unknown) => readPageState(`?timeline=${encodeURIComponent(JSON.stringify(items))}`, c);
    expect(bad([['a', 0.5, 0, 2, 4]])).toMatchObject({ timeline: [], problem: "The link's timeline segment 1 is out of range and left out." });
    const oneBad = bad([['a', 3, 0, 2, 4], ['b', 3, -1, 2, 4], ['c', 2, 1, 2, 4], 'x']);
    expect(oneBad.problem).toBe("The link's timeline segments 2, 4 are out of range and left out.");
    expect(oneBad.timeline.map((s) => s.prompt)).toEqual(['a', 'c']);
  });

  it('keeps the segments of a too-long timeline that fit in 60 s, in order, and says how many were left out', () => {
    const bad = (items: unknown) => readPageState(`?timeline=${encodeURIComponent(JSON.stringify(items))}`, c);
    const long = bad(Array(7).fill(['a', 9, 0, 2, 4]));
    expect(long.timeline).toHaveLength(6);
    expect(long.problem).toBe("The link's timeline lasts 63.0 s, over 60 s: the segment that passes it was left out.");
    // 41 of 1.5 s: 61.5 s, the timeline the Add storm made; 40 stay (60 s exactly).
    const storm = bad(Array(41).fill(['walk', 1.5, 0, 2, 4]));
    expect(storm.timeline).toHaveLength(40);
    expect(storm.problem).toBe("The link's timeline lasts 61.5 s, over 60 s: the segment that passes it was left out.");
    expect(bad([['a', 9, 0, 2, 4], ...Array(6).fill(['b', 9.8, 0, 2, 4]), ['c', 1, 0, 2, 4]]).problem).toBe(
      "The link's timeline lasts 68.8 s, over 60 s: the 2 segments that pass it were left out.",
    );
    expect(readPageState('?timeline=%5B', c).problem).toBe("The link's timeline is not readable JSON; it was left out.");
  });
});
