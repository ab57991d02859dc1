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
  const timeline = items.map((item) => readSegment(item, c));
  const bad = timeline.findIndex((s) => s === null);
  if (bad >= 0) return { timeline: [], problem: `The link's timeline segment ${bad + 1} is out of range; the timeline was left out.` };
  const kept = timeline as SegmentSpec[];
  if (kept.reduce((sum, s) => sum + s.seconds, 0) > MAX_TOTAL_S + 1e-9) {
    return { timeline: [], problem: `The link's timeline lasts over ${MAX_TOTAL_S} s; it was left out.` };
  }
  return { timeline: kept, problem: null };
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
