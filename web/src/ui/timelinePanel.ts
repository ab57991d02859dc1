/**
 * The timeline: segments (prompt, seconds, seed, NFE, ω each) that web/src/motion/timeline.ts
 * joins into one motion. Add takes the controls' current values; each row edits its own values
 * and has Up / Down / Remove buttons that keep the keyboard focus on the moved row.
 */
import type { Manifest, RangeControl } from '../manifest';
import { MAX_TOTAL_S, SEGMENT_SECONDS, timelineProblem } from '../motion/timeline';
import type { GenerateParams } from '../protocol';
import { parseSeed } from './controls';
import { el } from './dom';
import type { SegmentSpec } from './pageState';

export interface TimelinePanel {
  readonly root: HTMLElement;
  read(): SegmentSpec[];
  set(segments: readonly SegmentSpec[]): void;
  /** Why the segments cannot be generated as they are, or null. */
  problem(): string | null;
  setBusy(busy: boolean): void;
}

export interface TimelineEvents {
  /** The controls' values, for a new segment. */
  current(): GenerateParams;
  onGenerate(): void;
  onChange(): void;
}

interface Row {
  readonly item: HTMLLIElement;
  read(): SegmentSpec | string;
}

function field(id: string, label: string, input: HTMLInputElement): HTMLElement {
  return el('div', { className: 'segment-field' }, [el('label', { text: label, attrs: { for: id } }), input]);
}

function numberInput(id: string, value: number, range: RangeControl, step: number): HTMLInputElement {
  return el('input', { attrs: { id, type: 'number', min: String(range.min), max: String(range.max), step: String(step), value: String(value) } });
}

function readNumber(input: HTMLInputElement, range: RangeControl, integer: boolean, name: string, k: number): number | string {
  const value = Number(input.value);
  const ok = input.value.trim() !== '' && Number.isFinite(value) && value >= range.min && value <= range.max && (!integer || Number.isInteger(value));
  input.setAttribute('aria-invalid', String(!ok));
  return ok ? value : `Segment ${k}: ${name} must be ${integer ? 'a whole number' : 'a number'} from ${range.min} to ${range.max}; "${input.value}" is not.`;
}

export function createTimelinePanel(manifest: Manifest, events: TimelineEvents): TimelinePanel {
  const c = manifest.controls;
  const secondsRange: RangeControl = { ...c.seconds, min: SEGMENT_SECONDS.min, max: SEGMENT_SECONDS.max };
  const list = el('ol', { className: 'segments', attrs: { id: 'timeline-segments', 'aria-label': 'Segments' } });
  const total = el('p', { className: 'hint', attrs: { id: 'timeline-total', 'aria-live': 'polite' } });
  const add = el('button', { text: 'Add segment', attrs: { id: 'timeline-add', type: 'button' } });
  const generate = el('button', { text: 'Generate timeline', attrs: { id: 'timeline-generate', type: 'button' } });
  let rows: Row[] = [];

  /** Seconds of the rows that read (a row with a bad number counts nothing until fixed). */
  const totalSeconds = () => rows.map((r) => r.read()).reduce((sum, s) => sum + (typeof s === 'string' ? 0 : s.seconds), 0);
  const describeTotal = (sum: number) =>
    rows.length === 0 ? 'No segments: Add takes the prompt and controls above.' : `${rows.length} segment${rows.length === 1 ? '' : 's'}, ${sum.toFixed(1)} s of ${MAX_TOTAL_S} s.`;

  const changed = () => {
    const sum = totalSeconds();
    total.textContent = describeTotal(sum);
    generate.disabled = rows.length === 0;
    add.disabled = sum + SEGMENT_SECONDS.min > MAX_TOTAL_S + 1e-9;
    events.onChange();
  };

  const render = (focus?: { index: number; action: string }) => {
    list.replaceChildren(...rows.map((r, k) => relabel(r, k)));
    if (focus) {
      const item = rows[focus.index]?.item;
      const button = item?.querySelector<HTMLButtonElement>(`button[data-action="${focus.action}"]:not(:disabled)`) ?? item?.querySelector<HTMLButtonElement>('button:not(:disabled)');
      (button ?? add).focus();
    }
    changed();
  };

  const move = (row: Row, by: number, action: string) => {
    const from = rows.indexOf(row);
    const to = from + by;
    if (to < 0 || to >= rows.length) return;
    rows.splice(from, 1);
    rows.splice(to, 0, row);
    render({ index: to, action });
  };
  const remove = (row: Row) => {
    const at = rows.indexOf(row);
    rows.splice(at, 1);
    render({ index: Math.min(at, rows.length - 1), action: 'remove' });
  };

  /** Ids and labels follow the row's position, so "Segment 2" is always the second one. */
  const relabel = (row: Row, k: number): HTMLLIElement => {
    const n = k + 1;
    row.item.setAttribute('aria-label', `Segment ${n}`);
    for (const input of row.item.querySelectorAll<HTMLInputElement>('input')) {
      const name = input.dataset.name as string;
      input.id = `segment-${n}-${name}`;
      input.previousElementSibling?.setAttribute('for', input.id);
    }
    for (const button of row.item.querySelectorAll<HTMLButtonElement>('button')) {
      const action = button.dataset.action as string;
      button.setAttribute('aria-label', `${action === 'up' ? 'Move up' : action === 'down' ? 'Move down' : 'Remove'} segment ${n}`);
      if (action === 'up') button.disabled = k === 0;
      if (action === 'down') button.disabled = k === rows.length - 1;
    }
    return row.item;
  };

  const makeRow = (s: SegmentSpec): Row => {
    const prompt = el('input', { attrs: { type: 'text', value: s.prompt, autocomplete: 'off', 'data-name': 'prompt' } });
    const seconds = numberInput('', s.seconds, secondsRange, 0.1);
    const seed = el('input', { attrs: { type: 'text', inputmode: 'numeric', autocomplete: 'off', value: String(s.seed) } });
    const nfe = numberInput('', s.nfe, c.nfe, 1);
    const omega = numberInput('', s.omega, c.omega, c.omega.step ?? 0.5);
    seconds.dataset.name = 'seconds';
    seed.dataset.name = 'seed';
    nfe.dataset.name = 'nfe';
    omega.dataset.name = 'omega';
    const button = (action: string, text: string) => el('button', { text, attrs: { type: 'button', 'data-action': action } });
    const up = button('up', '↑');
    const down = button('down', '↓');
    const drop = button('remove', '✕');
    const item = el('li', { className: 'segment' }, [
      field('', 'Prompt', prompt),
      el('div', { className: 'segment-numbers' }, [field('', 'Seconds', seconds), field('', 'Seed', seed), field('', 'NFE', nfe), field('', 'ω', omega)]),
      el('div', { className: 'segment-actions' }, [up, down, drop]),
    ]);
    const row: Row = {
      item,
      read() {
        const k = rows.indexOf(row) + 1;
        const parsed = parseSeed(seed.value, c.seed);
        seed.setAttribute('aria-invalid', String('problem' in parsed));
        const values = [readNumber(seconds, secondsRange, false, 'seconds', k), readNumber(nfe, c.nfe, true, 'NFE', k), readNumber(omega, c.omega, false, 'ω', k)];
        const problem = values.find((v) => typeof v === 'string') ?? ('problem' in parsed ? `Segment ${k}: ${parsed.problem}` : undefined);
        if (typeof problem === 'string') return problem;
        const [sec, steps, w] = values as number[];
        return { prompt: prompt.value, seconds: sec as number, seed: 'seed' in parsed ? parsed.seed : 0, nfe: steps as number, omega: w as number };
      },
    };
    up.addEventListener('click', () => move(row, -1, 'up'));
    down.addEventListener('click', () => move(row, 1, 'down'));
    drop.addEventListener('click', () => remove(row));
    for (const input of [prompt, seconds, seed, nfe, omega]) input.addEventListener('change', changed);
    prompt.addEventListener('keydown', (event) => {
      if (event.key === 'Enter') {
        event.preventDefault();
        events.onGenerate();
      }
    });
    return row;
  };

  add.addEventListener('click', () => {
    const current = events.current();
    const seconds = Math.min(SEGMENT_SECONDS.max, Math.max(SEGMENT_SECONDS.min, current.seconds));
    const sum = totalSeconds();
    // Refused here, not at Generate: the panel never shows a timeline it cannot generate.
    if (sum + seconds > MAX_TOTAL_S + 1e-9) {
      const room = Math.floor((MAX_TOTAL_S - sum) * 10 + 1e-6) / 10;
      total.textContent = `${describeTotal(sum)} Not added: a ${seconds.toFixed(1)} s segment would make ${(sum + seconds).toFixed(1)} s; set Seconds to ${room.toFixed(1)} s or less, or remove a segment.`;
      return;
    }
    rows.push(makeRow({ ...current, seconds }));
    render();
    rows[rows.length - 1]?.item.querySelector('input')?.focus();
  });
  generate.addEventListener('click', events.onGenerate);

  const root = el('section', { className: 'timeline-panel', attrs: { 'aria-label': 'Timeline' } }, [
    el('h2', { text: 'Timeline' }),
    el('p', { className: 'hint', text: `Segments of ${SEGMENT_SECONDS.min}–${SEGMENT_SECONDS.max} s, up to ${MAX_TOTAL_S} s in all, joined into one motion.` }),
    list,
    total,
    el('div', { className: 'actions' }, [add, generate]),
  ]);
  render();

  const read = (): SegmentSpec[] => rows.map((r) => r.read()).filter((s): s is SegmentSpec => typeof s !== 'string');
  return {
    root,
    read,
    set(segments) {
      rows = segments.map(makeRow);
      render();
    },
    problem() {
      const problem = rows.map((r) => r.read()).find((s): s is string => typeof s === 'string');
      return problem ?? timelineProblem(read().map((s) => s.seconds));
    },
    setBusy(busy) {
      generate.textContent = busy ? 'Generating…' : 'Generate timeline';
      generate.setAttribute('aria-busy', String(busy));
    },
  };
}
