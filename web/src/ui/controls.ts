/**
 * Prompt box, example prompts, NFE / omega / duration sliders and the seed.
 * Ranges come from manifest.controls. Releasing a slider, Ctrl+Enter in the
 * prompt, an example, the dice or the button asks for a generation.
 */
import type { Manifest, RangeControl } from '../manifest';
import type { GenerateParams } from '../protocol';
import { el } from './dom';

/** idle; waiting: a request waits for the models; generating: the worker runs one. */
export type BusyState = 'idle' | 'waiting' | 'generating';

export interface Controls {
  readonly root: HTMLElement;
  read(): GenerateParams;
  /** Why the controls cannot be used as they are (an invalid seed), or null. */
  problem(): string | null;
  /** Sets slider values (and their labels) without asking for a generation. */
  setNfe(nfe: number): void;
  /** Sets every control (a link's state) without asking for a generation. */
  setParams(params: GenerateParams): void;
  /** Whether "Clean up feet" is ticked. */
  cleanup(): boolean;
  setCleanup(on: boolean): void;
  setBusy(state: BusyState): void;
}

const UINT32_COUNT = 4294967296;

export function randomSeed(range: RangeControl): number {
  const [value] = crypto.getRandomValues(new Uint32Array(1));
  const span = range.max - range.min + 1;
  return range.min + ((value as number) % Math.min(span, UINT32_COUNT));
}

/** The seed typed, or the reason it is refused: only whole numbers in the manifest's range, written as digits. */
export function parseSeed(text: string, range: RangeControl): { seed: number } | { problem: string } {
  const trimmed = text.trim();
  const value = /^\d{1,16}$/.test(trimmed) ? Number(trimmed) : Number.NaN;
  if (Number.isSafeInteger(value) && value >= range.min && value <= range.max) return { seed: value };
  const shown = trimmed.length > 24 ? `${trimmed.slice(0, 24)}…` : trimmed;
  return { problem: `Seed must be a whole number from ${range.min} to ${range.max}; "${shown}" is not. Type one, or press the dice for a random seed.` };
}

interface Slider {
  readonly row: HTMLElement;
  readonly input: HTMLInputElement;
  sync(): void;
}

function slider(id: string, label: string, range: RangeControl, step: number, format: (v: number) => string): Slider {
  const input = el('input', {
    attrs: { id, type: 'range', min: String(range.min), max: String(range.max), step: String(step), value: String(range.default) },
  });
  const output = el('output', { attrs: { for: id, id: `${id}-value` } });
  const sync = () => {
    output.textContent = format(Number(input.value));
  };
  sync();
  input.addEventListener('input', sync);
  const row = el('div', { className: 'control' }, [el('label', { text: label, attrs: { for: id } }), input, output]);
  return { row, input, sync };
}

/**
 * A disclosure of buttons, not a <select>: a closed select changes its value on ArrowDown,
 * so every key press picked an example and started a generation. Here the keys only move
 * the focus; Enter or a click on an example uses it.
 */
function examplesMenu(examples: readonly string[], onPick: (text: string) => void): HTMLDetailsElement {
  const menu = el('details', { className: 'examples', attrs: { id: 'examples' } });
  const summary = el('summary', { text: `Examples (${examples.length})` });
  const list = el('ul', { attrs: { 'aria-label': 'Example prompts' } });
  for (const text of examples) {
    const button = el('button', { text, attrs: { type: 'button', class: 'example' } });
    button.addEventListener('click', () => {
      menu.open = false;
      summary.focus();
      onPick(text);
    });
    list.append(el('li', {}, [button]));
  }
  menu.addEventListener('keydown', (event) => {
    if (event.key === 'Escape' && menu.open) {
      menu.open = false;
      summary.focus();
    }
  });
  menu.append(summary, list);
  return menu;
}

const BUSY_LABEL: Record<BusyState, string> = { idle: 'Generate', waiting: 'Waiting for the models…', generating: 'Generating…' };

export function createControls(manifest: Manifest, onGenerate: () => void, onCleanup: () => void = () => undefined): Controls {
  const c = manifest.controls;
  const prompt = el('textarea', {
    attrs: { id: 'prompt', rows: '3', placeholder: 'Describe a motion. Leave empty for unconditional motion.', 'aria-describedby': 'generate-hint' },
  });
  prompt.value = manifest.examples[0] ?? '';
  prompt.addEventListener('keydown', (event) => {
    if (event.key === 'Enter' && (event.ctrlKey || event.metaKey)) {
      event.preventDefault();
      onGenerate();
    }
  });
  const examples = examplesMenu(manifest.examples, (text) => {
    prompt.value = text;
    onGenerate();
  });

  const nfe = slider('nfe', 'Steps (NFE)', c.nfe, 1, (v) => String(v));
  const omega = slider('omega', 'Guidance ω', c.omega, c.omega.step ?? 0.5, (v) => v.toFixed(1));
  const seconds = slider('seconds', 'Duration', c.seconds, c.seconds.step ?? 0.1, (v) => `${v.toFixed(1)} s`);
  for (const s of [nfe, omega, seconds]) s.input.addEventListener('change', onGenerate);

  // Text, not type=number: a number field reads "abc" as "" and "1e20" as a number, so the
  // page could neither quote what was typed nor refuse it.
  const seed = el('input', {
    attrs: { id: 'seed', type: 'text', inputmode: 'numeric', autocomplete: 'off', spellcheck: 'false', value: String(c.seed.default) },
  });
  seed.addEventListener('change', onGenerate);
  const dice = el('button', { text: '⚄', attrs: { id: 'dice', type: 'button', title: 'Random seed', 'aria-label': 'Random seed' } });
  dice.addEventListener('click', () => {
    seed.value = String(randomSeed(c.seed));
    onGenerate();
  });
  // The clean-up runs on the page after the worker: toggling it re-shows the motion, no new generation.
  const cleanup = el('input', { attrs: { id: 'cleanup', type: 'checkbox', checked: '', 'aria-describedby': 'cleanup-hint' } });
  cleanup.addEventListener('change', onCleanup);
  const cleanupRow = el('div', { className: 'cleanup' }, [
    cleanup,
    el('label', { text: 'Clean up feet', attrs: { for: 'cleanup' } }),
    el('span', { className: 'hint', text: 'planted feet, above the floor, fixed bone lengths', attrs: { id: 'cleanup-hint' } }),
  ]);
  const generate = el('button', { text: BUSY_LABEL.idle, attrs: { id: 'generate', type: 'button' } });
  generate.addEventListener('click', onGenerate);
  // Touch screens have no Ctrl+Enter to offer: style.css shows one of the two.
  const hint = el('span', { className: 'hint', attrs: { id: 'generate-hint' } }, [
    el('span', { className: 'keys-hint', text: 'Ctrl+Enter generates; releasing a slider regenerates.' }),
    el('span', { className: 'touch-hint', text: 'Releasing a slider regenerates.' }),
  ]);

  const root = el('section', { className: 'controls', attrs: { 'aria-label': 'Controls' } }, [
    el('label', { text: 'Prompt', attrs: { for: 'prompt' } }),
    prompt,
    examples,
    nfe.row,
    omega.row,
    seconds.row,
    el('div', { className: 'control' }, [el('label', { text: 'Seed', attrs: { for: 'seed' } }), seed, dice]),
    cleanupRow,
    el('div', { className: 'actions' }, [generate, hint]),
  ]);

  const problem = (): string | null => {
    const parsed = parseSeed(seed.value, c.seed);
    const bad = 'problem' in parsed;
    seed.setAttribute('aria-invalid', String(bad));
    return bad ? parsed.problem : null;
  };
  const read = (): GenerateParams => {
    const parsed = parseSeed(seed.value, c.seed);
    return {
      prompt: prompt.value,
      nfe: clampInt(Number(nfe.input.value), c.nfe),
      omega: clamp(Number(omega.input.value), c.omega),
      seconds: clamp(Number(seconds.input.value), c.seconds),
      seed: 'seed' in parsed ? parsed.seed : c.seed.default,
    };
  };
  return {
    root,
    read,
    problem,
    setNfe(value) {
      nfe.input.value = String(value);
      nfe.sync();
    },
    setParams(p) {
      prompt.value = p.prompt;
      for (const [s, v] of [[nfe, p.nfe], [omega, p.omega], [seconds, p.seconds]] as const) {
        s.input.value = String(v);
        s.sync();
      }
      seed.value = String(p.seed);
    },
    cleanup: () => cleanup.checked,
    setCleanup(on) {
      cleanup.checked = on;
    },
    setBusy(state) {
      generate.textContent = BUSY_LABEL[state];
      generate.setAttribute('aria-busy', String(state !== 'idle'));
      root.dataset.busy = state;
    },
  };
}

function clamp(value: number, range: RangeControl): number {
  return Number.isFinite(value) ? Math.min(range.max, Math.max(range.min, value)) : range.default;
}

function clampInt(value: number, range: RangeControl): number {
  return Math.round(clamp(value, range));
}
