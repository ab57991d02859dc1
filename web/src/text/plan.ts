/**
 * A prompt as a plan: ordered segments, each with its text, action, style, seconds, whether the
 * model can perform it, and the body part it drives ("whole", or the arms / one arm of a gesture
 * riding on a locomotion). The TypeScript twin of python/mlct/inference/plan.py, step for step:
 * tests/web/plan.test.ts replays Python's plans from tests/vectors/plan.json. Pure: the lexicon is
 * public/models/plan_lexicon.json (listed in the manifest as `plan`), decoded once by lexiconOf().
 */

export const MAX_TOTAL_S = 60; // the timeline's (web/src/motion/timeline.ts)
export const SEGMENT_SECONDS = [1, 9.8] as const;
const PRONOUNS = ['he', 'she', 'they', 'it', 'we', 'i', 'you'];
const BASE_AFTER = ['to', 'can', 'will', 'must', 'should', 'please', 'lets', "let's", 'and', 'then', "n't", 'dont', "don't", 'would', 'could', 'shall', 'may', 'might', ...PRONOUNS];
const AS_NOT = ['if', 'though', 'well', 'much', 'many', 'soon', 'long', 'far', 'fast', 'high', 'a', 'an', 'the'];
const SIDE_WORDS = ['left', 'right', 'both', 'hand', 'hands', 'arm', 'arms', 'leg', 'legs', 'foot', 'fist'];
const SECONDS_WORDS = ['second', 'seconds', 'sec', 'secs', 's'];
const PUNCTUATION = ',;.!?:';
/** obj[key] when obj has it as its own key: a prompt's word ("constructor") is never a prototype's. */
function own<T>(obj: Readonly<Record<string, T>>, key: string): T | undefined {
  return Object.hasOwn(obj, key) ? obj[key] : undefined;
}
const TOKEN = /\d+(?:\.\d+)?|[a-z]+(?:[-'][a-z]+)*|[,;.!?:]/g;

/** plan_lexicon.json as mlct.inference.plan_lexicon writes it. */
export interface PlanLexiconFile {
  readonly format: number;
  readonly verbs: readonly string[];
  readonly actions: Readonly<Record<string, { verbs: string[]; nouns: string[]; needs?: string[][] }>>;
  readonly styles_of: Readonly<Record<string, string[]>>;
  readonly typical_seconds: Readonly<Record<string, number>>;
  readonly governed: Readonly<Record<string, string[]>>;
  readonly light: readonly string[];
  readonly light_objects: readonly string[];
  readonly phrasal_unknown: Readonly<Record<string, string[]>>;
  readonly unknown_nouns: readonly string[];
  readonly unknown_noun_exempt_after: readonly string[];
  readonly gestures: Readonly<Record<string, string>>;
  readonly locomotion: readonly string[];
  readonly nearest: Readonly<Record<string, string[]>>;
  readonly styles: Readonly<Record<string, string[]>>;
  readonly style_names: Readonly<Record<'dataset-1' | 'dataset-2' | 'both', Record<string, string>>>;
  readonly numbers: Readonly<Record<string, number>>;
  readonly repeats: Readonly<Record<string, number>>;
  readonly determiners: readonly string[];
  readonly prepositions: readonly string[];
  readonly plural_nouns: readonly string[];
  readonly ignore: readonly string[];
}

type Kind = 'base' | 's' | 'ing';
interface Form {
  readonly lemma: string;
  readonly kind: Kind;
  readonly noun: boolean;
}

/** The lexicon decoded once: verb forms, and the word lists as sets. */
export interface PlanLexicon {
  readonly raw: PlanLexiconFile;
  readonly forms: ReadonlyMap<string, Form>;
  readonly order: readonly string[];
  readonly sets: Readonly<Record<'determiners' | 'prepositions' | 'plural' | 'ignore' | 'light' | 'lightObjects' | 'unknownNouns' | 'exempt' | 'styleWords' | 'familyVerbs' | 'familyNouns', ReadonlySet<string>>>;
}

export interface PlanSegment {
  readonly text: string;
  readonly action: string;
  readonly style: string;
  seconds: number;
  start: number;
  readonly known: boolean;
  /** "whole", or the part a gesture layer drives ("arms", "left_arm", "right_arm"). */
  readonly layer: string;
  /** The words that made the segment unknown. */
  readonly unknown: readonly string[];
}

export interface Plan {
  readonly prompt: string;
  readonly segments: readonly PlanSegment[];
  readonly unknown: readonly string[];
  readonly seconds: number;
}

export function lexiconOf(raw: PlanLexiconFile): PlanLexicon {
  if (raw?.format !== 1) throw new Error(`plan lexicon format ${String(raw?.format)}, expected 1: re-run \`mlct plan --rebuild-lexicon\``);
  const forms = new Map<string, Form>();
  for (const line of raw.verbs) {
    const parts = line.split(' ');
    const lemma = parts[0] as string;
    const noun = parts.length > 3;
    for (const [form, kind] of [[parts[0], 'base'], [parts[2], 's'], [parts[1], 'ing']] as [string, Kind][]) {
      if (!forms.has(form)) forms.set(form, { lemma, kind, noun });
    }
  }
  const order = Object.keys(raw.actions);
  const all = (lists: Iterable<readonly string[]>) => new Set([...lists].flat());
  return {
    raw,
    forms,
    order,
    sets: {
      determiners: new Set(raw.determiners),
      prepositions: new Set(raw.prepositions),
      plural: new Set(raw.plural_nouns),
      ignore: new Set(raw.ignore),
      light: new Set(raw.light),
      lightObjects: new Set(raw.light_objects),
      unknownNouns: new Set(raw.unknown_nouns),
      exempt: new Set(raw.unknown_noun_exempt_after),
      styleWords: all(Object.values(raw.styles)),
      familyVerbs: all(order.map((a) => raw.actions[a]!.verbs)),
      familyNouns: all(order.map((a) => raw.actions[a]!.nouns)),
    },
  };
}

/** Lowercase words, numbers and punctuation; "person's" -> "person"; "3s" -> "3", "s". */
export function tokens(prompt: string): string[] {
  let text = prompt.toLowerCase().replaceAll('\u2019', "'").replaceAll("'s ", ' ').replaceAll("'s", ' ');
  text = text.replace(/(\d)([a-z])/g, '$1 $2');
  return text.match(TOKEN) ?? [];
}

interface Part {
  words: string[];
  sim: boolean;
  repeat: number;
  seconds: number | null;
  action: string | null;
  unknown: string[];
  style: string | null;
  verb: string | null;
}

function newPart(words: string[], sim = false): Part {
  return { words, sim, repeat: 1, seconds: null, action: null, unknown: [], style: null, verb: null };
}

function numberOf(word: string, lex: PlanLexicon): number | null {
  if (/^\d+(?:\.\d+)?$/.test(word)) return Number(word);
  const value = own(lex.raw.numbers, word);
  return value === undefined ? null : value;
}

function verbStart(words: readonly string[], i: number, lex: PlanLexicon): boolean {
  if (i >= words.length) return false;
  const w = words[i] as string;
  if (['then', 'slowly', 'quickly', 'also', 'finally', 'immediately', 'suddenly'].includes(w)) return verbStart(words, i + 1, lex);
  if (lex.sets.plural.has(w) || lex.sets.determiners.has(w) || PRONOUNS.includes(w)) return PRONOUNS.includes(w);
  return lex.forms.has(w);
}

const SAME_TIME = ['the', 'same', 'time'];
const sliceIs = (words: readonly string[], from: number, expected: readonly string[]) => expected.every((e, k) => words[from + k] === e);

/** Parts at the sequence and simultaneity words, in time order. */
export function splitParts(words: readonly string[], lex: PlanLexicon): Part[] {
  const parts: Part[] = [];
  let current: string[] = [];
  let simNext = false;
  const swap: [number, string][] = [];
  let lead = false;
  const close = (nextSim: boolean) => {
    if (current.length) {
      parts.push(newPart(current, simNext && parts.length > 0));
      current = [];
      simNext = nextSim || (lead && parts.length === 1);
      lead = false;
    } else {
      lead = lead || (nextSim && parts.length === 0);
      simNext = simNext || nextSim;
    }
  };
  const acts = lex.raw.actions;
  const verbsOf = (names: Iterable<string>) => new Set([...names].flatMap((a) => own(acts, a)?.verbs ?? []));
  const gestureVerbs = verbsOf(Object.keys(lex.raw.gestures));
  const locoVerbs = verbsOf(lex.raw.locomotion);
  for (let i = 0; i < words.length; i++) {
    const w = words[i] as string;
    const nxt = words[i + 1] ?? '';
    const last = current[current.length - 1];
    const form = lex.forms.get(w);
    if (form?.kind === 'ing' && gestureVerbs.has(form.lemma) && last !== undefined && !lex.sets.determiners.has(last) && current.some((x) => locoVerbs.has(lex.forms.get(x)?.lemma ?? ''))) {
      // "walks forward waving": the participle rides on the locomotion
      close(true);
      current.push(w);
    } else if (PUNCTUATION.includes(w)) close(false);
    else if (['then', 'finally', 'afterwards', 'afterward', 'later', 'next'].includes(w) && !(w === 'next' && last !== undefined && lex.sets.prepositions.has(last))) close(false);
    else if (w === 'after' && nxt === 'that') {
      close(false);
      i += 1;
    } else if (w === 'followed' && nxt === 'by') {
      close(false);
      i += 1;
    } else if (w === 'and' && sliceIs(words, i + 1, ['at', ...SAME_TIME])) {
      close(true);
      i += 4;
    } else if (w === 'at' && sliceIs(words, i + 1, SAME_TIME)) {
      if (current.length) {
        parts.push(newPart(current, true));
        current = [];
        simNext = false;
      } else simNext = true;
      i += 3;
    } else if (w === 'simultaneously') {
      if (current.length) {
        parts.push(newPart(current, true));
        current = [];
        simNext = false;
      } else simNext = true;
    } else if (w === 'and' && (nxt === 'then' || verbStart(words, i + 1, lex))) close(false);
    else if (['while', 'whilst', 'meanwhile'].includes(w)) close(true);
    else if (
      w === 'as' &&
      !AS_NOT.includes(nxt) &&
      last !== 'as' &&
      (PRONOUNS.includes(nxt) || ['s', 'ing'].includes(lex.forms.get(nxt)?.kind ?? '')) &&
      !(last !== undefined && ['such', 'same'].includes(last))
    ) close(true);
    else if (w === 'before' || w === 'after') {
      close(false);
      swap.push([parts.length, w]);
    } else current.push(w);
  }
  close(false);
  for (const [index, word] of swap) {
    if (word === 'before' && index === 0 && parts.length > 1) [parts[0], parts[1]] = [parts[1] as Part, parts[0] as Part];
    else if (word === 'after' && index > 0 && index < parts.length) [parts[index - 1], parts[index]] = [parts[index] as Part, parts[index - 1] as Part];
  }
  return parts;
}

function familyTokens(words: readonly string[], action: string, lex: PlanLexicon): number[] {
  const entry = lex.raw.actions[action]!;
  const governed = lex.raw.governed;
  const out: number[] = [];
  words.forEach((w, i) => {
    if (entry.nouns.includes(w)) {
      out.push(i);
      return;
    }
    const lemma = lex.forms.get(w)?.lemma ?? w;
    const rule = own(governed, lemma);
    if (entry.verbs.includes(lemma) && (rule === undefined || words.slice(i + 1).some((x) => rule.includes(x)))) out.push(i);
  });
  return out;
}

/** The action a part names and the index of its word (see Python's choose_action). */
export function chooseAction(words: readonly string[], lex: PlanLexicon): [string | null, number | null] {
  let best: [number, string, number] | null = null;
  for (const action of lex.order) {
    const found = familyTokens(words, action, lex);
    if (!found.length) continue;
    const needs = lex.raw.actions[action]!.needs ?? [];
    if (needs.every((group) => words.some((w) => group.includes(w)))) {
      if (best === null || needs.length > best[0]) best = [needs.length, action, found[0] as number];
    }
  }
  return best ? [best[1], best[2]] : [null, null];
}

function isCandidate(words: readonly string[], i: number, first: number, lex: PlanLexicon): boolean {
  const w = words[i] as string;
  const form = lex.forms.get(w);
  if (!form || lex.sets.ignore.has(w) || lex.sets.styleWords.has(w)) return false;
  const prev = i > 0 ? (words[i - 1] as string) : '';
  if (form.kind === 's') {
    if (lex.sets.plural.has(w) || lex.sets.determiners.has(prev) || lex.sets.prepositions.has(prev) || numberOf(prev, lex) !== null) return false;
    return !(i > first && isCandidate(words, i - 1, first, lex) && lex.forms.get(prev)!.kind !== 'base');
  }
  if (form.kind === 'ing') return !lex.sets.determiners.has(prev);
  if (i === first) return !(form.noun && words.slice(i + 1).some((x) => (lex.forms.get(x)?.kind ?? 'base') !== 'base'));
  if (prev === 'to') {
    const after = words[i + 1] ?? '';
    return !form.noun || lex.sets.determiners.has(after) || lex.sets.prepositions.has(after);
  }
  return BASE_AFTER.includes(prev);
}

function objectOf(words: readonly string[], start: number, lex: PlanLexicon): string[] {
  const out: string[] = [];
  for (const w of words.slice(start)) {
    if (lex.sets.prepositions.has(w) || PUNCTUATION.includes(w) || w === 'and' || w === 'then') break;
    if (lex.sets.determiners.has(w) || lex.sets.ignore.has(w) || numberOf(w, lex) !== null) continue;
    out.push(w);
  }
  return out;
}

/** The words of a part that name an action outside the vocabulary. */
export function unknownWords(words: readonly string[], lex: PlanLexicon): string[] {
  const { raw, sets } = lex;
  let first = words.findIndex((w) => !sets.ignore.has(w));
  if (first < 0) first = 0;
  const out: string[] = [];
  words.forEach((w, i) => {
    const nxt = words[i + 1] ?? '';
    if (sets.unknownNouns.has(w) && !(i > 0 && (sets.exempt.has(words[i - 1] as string) || (i > 1 && sets.exempt.has(words[i - 2] as string) && sets.determiners.has(words[i - 1] as string))))) {
      out.push(w);
      return;
    }
    if (!isCandidate(words, i, first, lex)) return;
    const lemma = lex.forms.get(w)!.lemma;
    if ((own(raw.phrasal_unknown, lemma) ?? []).includes(nxt)) out.push(`${lemma} ${nxt}`);
    else if (sets.light.has(lemma) || sets.familyVerbs.has(lemma)) {
      if (sets.lightObjects.has(lemma)) {
        const obj = objectOf(words, i + 1, lex);
        if (obj.length && !obj.some((o) => sets.familyNouns.has(o) || sets.familyVerbs.has(lex.forms.get(o)?.lemma ?? ''))) out.push(obj[obj.length - 1] as string);
      } else if (own(raw.governed, lemma) !== undefined && !sets.light.has(lemma) && !words.slice(i + 1).some((x) => own(raw.governed, lemma)!.includes(x)) && chooseAction(words, lex)[0] === null) {
        out.push(lemma);
      }
    } else out.push(lemma);
  });
  return [...new Set(out)];
}

/** The style concept the words ask for (most style words; ties in the vocabulary's order). */
export function styleOf(words: readonly string[], lex: PlanLexicon): string | null {
  let best: string | null = null;
  let count = 0;
  for (const [style, vocab] of Object.entries(lex.raw.styles)) {
    const n = words.filter((w) => vocab.includes(w)).length;
    if (n > count) [best, count] = [style, n];
  }
  return best;
}

/** The style concept spelled as the action's dataset spells it; "normal" when it has none such. */
export function labelStyle(action: string, concept: string | null, lex: PlanLexicon): string {
  const styles = own(lex.raw.styles_of, action) ?? ['normal'];
  if (concept === null) return 'normal';
  const names = lex.raw.style_names;
  if (own(names.both, concept) !== undefined) {
    const has1 = styles.includes('old');
    const has2 = styles.includes('elderly');
    const table = has1 && has2 ? names.both : has1 ? names['dataset-1'] : names['dataset-2'];
    concept = table[concept] as string;
  }
  return styles.includes(concept) ? concept : 'normal';
}

function readAmounts(part: Part, lex: PlanLexicon): void {
  const words = part.words;
  const kept: string[] = [];
  let i = 0;
  while (i < words.length) {
    const w = words[i] as string;
    const n = numberOf(w, lex);
    const nxt = words[i + 1] ?? '';
    if (n !== null && SECONDS_WORDS.includes(nxt) && (!['a', 'an'].includes(w) || nxt === 'second')) {
      part.seconds = n;
      if (kept[kept.length - 1] === 'for') kept.pop();
      i += 2;
      continue;
    }
    if (n !== null && nxt === 'few' && i + 2 < words.length && SECONDS_WORDS.includes(words[i + 2] as string)) {
      part.seconds = 3;
      i += 3;
      continue;
    }
    if (n !== null && nxt === 'times' && !['a', 'an'].includes(w)) {
      part.repeat = Math.max(1, Math.min(Math.trunc(n), 10));
      i += 2;
      continue;
    }
    const repeat = own(lex.raw.repeats, w);
    if (repeat !== undefined) {
      part.repeat = Math.trunc(repeat);
      i += 1;
      continue;
    }
    kept.push(w);
    i += 1;
  }
  part.words = kept;
}

function read(part: Part, lex: PlanLexicon): void {
  part.unknown = unknownWords(part.words, lex);
  const [action, index] = chooseAction(part.words, lex);
  part.action = action;
  part.verb = index !== null ? (part.words[index] as string) : null;
  part.style = styleOf(part.words, lex);
}

function nearest(part: Part, lex: PlanLexicon): string {
  for (const word of part.unknown) {
    const lemma = word.split(' ')[0] as string;
    for (const [action, words] of Object.entries(lex.raw.nearest)) {
      if ((words.includes(lemma) || words.includes(word)) && own(lex.raw.actions, action) !== undefined) return action;
    }
  }
  return lex.order[0] as string;
}

function readParts(parts: Part[], lex: PlanLexicon): Part[] {
  for (const part of parts) {
    readAmounts(part, lex);
    read(part, lex);
  }
  const out: Part[] = [];
  let carried: Part | null = null;
  for (const part of parts) {
    const prev = out[out.length - 1];
    if (part.action === null && !part.unknown.length && prev?.verb && prev.action) {
      const nouns = lex.raw.actions[prev.action]!.nouns;
      if (part.words.some((w) => SIDE_WORDS.includes(w) || nouns.includes(w))) {
        part.words = [prev.verb, ...part.words];
        read(part, lex);
      }
    }
    if (part.action === null && !part.unknown.length) {
      if (carried === null) carried = { ...newPart([]), style: part.style, seconds: part.seconds };
      else {
        carried.style = carried.style || part.style;
        carried.seconds = carried.seconds || part.seconds;
      }
      continue;
    }
    if (carried !== null) {
      part.style = part.style || carried.style;
      part.seconds = part.seconds || carried.seconds;
      carried = null;
    }
    out.push(part);
  }
  return out;
}

/** To 0.1 s, halves up (as Python's _round). */
const round1 = (x: number) => Math.floor(x * 10 + 0.5) / 10;

function segmentOf(part: Part, layer: string, lex: PlanLexicon): PlanSegment {
  const action = part.action !== null ? part.action : nearest(part, lex);
  return {
    text: part.words.join(' '),
    action,
    style: labelStyle(action, part.style, lex),
    seconds: 0,
    start: 0,
    known: part.action !== null && !part.unknown.length,
    layer,
    unknown: [...part.unknown],
  };
}

function secondsOf(segs: readonly PlanSegment[], group: readonly Part[], lex: PlanLexicon): number {
  const asked = group.find((p) => p.seconds)?.seconds ?? null;
  const seconds = asked ? asked : (own(lex.raw.typical_seconds, segs[0]!.action) ?? 4);
  return Math.min(Math.max(round1(seconds), SEGMENT_SECONDS[0]), SEGMENT_SECONDS[1]);
}

function groupSegments(group: Part[], lex: PlanLexicon): [PlanSegment[], Part[]][] {
  if (group.length === 1) return [[[segmentOf(group[0] as Part, 'whole', lex)], group]];
  const loco = lex.raw.locomotion;
  const gestures = lex.raw.gestures;
  const walks = group.filter((p) => p.action !== null && loco.includes(p.action) && !p.unknown.length);
  if (!walks.length) return group.map((p) => [[segmentOf(p, 'whole', lex)], [p]]);
  const base = walks.find((p) => p.action !== loco[0]) ?? (walks[0] as Part);
  const span = [segmentOf(base, 'whole', lex)];
  const owners = [base];
  const after: [PlanSegment[], Part[]][] = [];
  for (const p of group) {
    if (walks.includes(p)) {
      if (p !== base) owners.push(p);
    } else if (p.unknown.length || (p.action !== null && own(gestures, p.action) !== undefined)) {
      span.push(segmentOf(p, p.unknown.length ? 'arms' : (gestures[p.action as string] as string), lex));
      owners.push(p);
    } else after.push([[segmentOf(p, 'whole', lex)], [p]]);
  }
  return [[span, owners], ...after];
}

/** The plan of a prompt (see python/mlct/inference/plan.py). */
export function plan(prompt: string, lex: PlanLexicon): Plan {
  const words = tokens(prompt);
  let parts = readParts(splitParts(words, lex), lex);
  if (!parts.length) parts = [newPart(words)];
  let style: string | null = null;
  for (const part of parts) style = part.style = part.style || style;
  const groups: Part[][] = [];
  for (const part of parts) {
    if (part.sim && groups.length) groups[groups.length - 1]!.push(part);
    else groups.push([part]);
  }
  const timed: [PlanSegment[], number][] = [];
  for (const group of groups) {
    for (const [segs, owners] of groupSegments(group, lex)) {
      const seconds = secondsOf(segs, owners, lex);
      for (let k = 0; k < (owners[0] as Part).repeat; k++) timed.push([segs.map((s) => ({ ...s })), seconds]);
    }
  }
  const total = timed.reduce((sum, [, s]) => sum + s, 0);
  const scale = total > MAX_TOTAL_S ? MAX_TOTAL_S / total : 1;
  const segments: PlanSegment[] = [];
  let start = 0;
  for (const [segs, given] of timed) {
    const seconds = scale < 1 ? Math.max(SEGMENT_SECONDS[0], Math.floor(given * scale * 10) / 10) : given;
    for (const s of segs) {
      s.seconds = seconds;
      s.start = round1(start);
      segments.push(s);
    }
    start += seconds;
  }
  const unknown = [...new Set(segments.flatMap((s) => s.unknown))];
  return { prompt, segments, unknown, seconds: round1(start) };
}
