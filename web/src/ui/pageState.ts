/**
 * What a link reproduces: the single prompt's controls, the timeline's segments and the clean-up
 * flag, in the page URL beside the runtime settings (backend, threads, stall), which it keeps.
 * Reading clamps every number into the manifest's ranges and drops what cannot be read, saying so.
 */
import type { Manifest, RangeControl } from '../manifest';
import { MAX_TOTAL_S, SEGMENT_SECONDS } from '../motion/timeline';
import type { GenerateParams } from '../protocol';

/** One timeline segment: its prompt and seconds, and its own seed, NFE and ω. */
export type SegmentSpec = GenerateParams;

export interface PageState {
  /** The single prompt's controls; null where the URL names none. */
  readonly single: GenerateParams | null;
  readonly timeline: readonly SegmentSpec[];
  readonly cleanup: boolean;
  /** Whether the motion shown was the timeline (else the single prompt): what opening the link generates. */
  readonly showTimeline: boolean;
  /** What the URL held that could not be used, for a notice; null when all of it was read. */
  readonly problem: string | null;
}

const KEYS = { prompt: 'prompt', nfe: 'nfe', omega: 'omega', seconds: 'seconds', seed: 'seed', cleanup: 'cleanup', timeline: 'timeline', show: 'show' } as const;

type Controls = Manifest['controls'];

function inRange(value: unknown, range: RangeControl, integer: boolean): number | null {
  if (typeof value !== 'number' || !Number.isFinite(value) || value < range.min || value > range.max) return null;
  if (integer && !Number.isInteger(value)) return null;
  return value;
}

/** A segment from its URL form [prompt, seconds, seed, nfe, omega]; null if any part is out of range. */
export function readSegment(item: unknown, c: Controls): SegmentSpec | null {
  if (!Array.isArray(item) || item.length !== 5 || typeof item[0] !== 'string') return null;
  const seconds = inRange(item[1], { ...c.seconds, min: SEGMENT_SECONDS.min, max: SEGMENT_SECONDS.max }, false);
  const seed = inRange(item[2], c.seed, true);
  const nfe = inRange(item[3], c.nfe, true);
  const omega = inRange(item[4], c.omega, false);
  if (seconds === null || seed === null || nfe === null || omega === null) return null;
  return { prompt: item[0], seconds, seed, nfe, omega };
}

export function segmentItem(s: SegmentSpec): [string, number, number, number, number] {
  return [s.prompt, s.seconds, s.seed, s.nfe, s.omega];
}

function readTimeline(text: string | null, c: Controls): { timeline: SegmentSpec[]; problem: string | null } {
  if (text === null) return { timeline: [], problem: null };
  let items: unknown;
  try {
    items = JSON.parse(text);
  } catch {
    return { timeline: [], problem: 'The link\'s timeline is not readable JSON; it was left out.' };
  }
  if (!Array.isArray(items)) return { timeline: [], problem: 'The link\'s timeline is not a list of segments; it was left out.' };
  // A bad segment, or one past the total, costs only itself: the rest of the timeline stays.
  const read = items.map((item) => readSegment(item, c));
  const bad = read.flatMap((s, k) => (s === null ? [k + 1] : []));
  const timeline: SegmentSpec[] = [];
  let total = 0;
  for (const s of read) if (s !== null) total += s.seconds;
  let sum = 0;
  let trimmed = 0;
  // The segments from the first that passes the limit on go: the start of the timeline stays as linked.
  for (const s of read) {
    if (s === null) continue;
    if (trimmed > 0 || sum + s.seconds > MAX_TOTAL_S + 1e-9) trimmed++;
    else {
      timeline.push(s);
      sum += s.seconds;
    }
  }
  const problems = [
    ...(bad.length > 0 ? [`The link's timeline segment${bad.length === 1 ? '' : 's'} ${bad.join(', ')} ${bad.length === 1 ? 'is' : 'are'} out of range and left out.`] : []),
    ...(trimmed > 0 ? [`The link's timeline lasts ${total.toFixed(1)} s, over ${MAX_TOTAL_S} s: ${trimmed === 1 ? 'the segment that passes it was' : `the ${trimmed} segments that pass it were`} left out.`] : []),
  ];
  return { timeline, problem: problems.length > 0 ? problems.join(' ') : null };
}

function readSingle(params: URLSearchParams, c: Controls): { single: GenerateParams | null; problem: string | null } {
  const prompt = params.get(KEYS.prompt);
  if (prompt === null) return { single: null, problem: null };
  const number = (key: string) => (params.has(key) ? Number(params.get(key)) : undefined);
  const pick = (key: string, range: RangeControl, integer: boolean) => {
    const value = number(key);
    return value === undefined ? range.default : inRange(value, range, integer);
  };
  const single = { prompt, nfe: pick(KEYS.nfe, c.nfe, true), omega: pick(KEYS.omega, c.omega, false), seconds: pick(KEYS.seconds, c.seconds, false), seed: pick(KEYS.seed, c.seed, true) };
  const bad = Object.entries(single).find(([, v]) => v === null);
  if (bad) return { single: null, problem: `The link's ${bad[0]} is out of range; the page's defaults are used.` };
  return { single: single as GenerateParams, problem: null };
}

export function readPageState(search: string, c: Controls): PageState {
  const params = new URLSearchParams(search);
  const { single, problem: singleProblem } = readSingle(params, c);
  const { timeline, problem: timelineProblem } = readTimeline(params.get(KEYS.timeline), c);
  const showTimeline = params.get(KEYS.show) === 'timeline' && timeline.length > 0;
  return { single, timeline, cleanup: params.get(KEYS.cleanup) !== '0', showTimeline, problem: singleProblem ?? timelineProblem };
}

/** The search string for this state, keeping every other parameter (runtime settings) as it was. */
export function writePageState(search: string, state: { single: GenerateParams; timeline: readonly SegmentSpec[]; cleanup: boolean; showTimeline: boolean }): string {
  const params = new URLSearchParams(search);
  const s = state.single;
  params.set(KEYS.prompt, s.prompt);
  params.set(KEYS.nfe, String(s.nfe));
  params.set(KEYS.omega, String(s.omega));
  params.set(KEYS.seconds, String(s.seconds));
  params.set(KEYS.seed, String(s.seed));
  if (state.cleanup) params.delete(KEYS.cleanup);
  else params.set(KEYS.cleanup, '0');
  if (state.timeline.length > 0) params.set(KEYS.timeline, JSON.stringify(state.timeline.map(segmentItem)));
  else params.delete(KEYS.timeline);
  if (state.showTimeline && state.timeline.length > 0) params.set(KEYS.show, 'timeline');
  else params.delete(KEYS.show);
  return `?${params.toString()}`;
}
