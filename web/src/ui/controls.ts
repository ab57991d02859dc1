/**
 * Prompt box, example prompts, NFE / omega / duration sliders and the seed.
 * Ranges come from manifest.controls. Releasing a slider, Ctrl+Enter in the
 * prompt, an example, the dice or the button asks for a generation.
 */
import type { Manifest, RangeControl } from '../manifest';
import type { GenerateParams } from '../protocol';
import { el } from './dom';

export interface Controls {
  readonly root: HTMLElement;
  read(): GenerateParams;
  /** Sets slider values (and their labels) without asking for a generation. */
  setNfe(nfe: number): void;
}

const UINT32_COUNT = 4294967296;

export function randomSeed(range: RangeControl): number {
  const [value] = crypto.getRandomValues(new Uint32Array(1));
  const span = range.max - range.min + 1;
  return range.min + ((value as number) % Math.min(span, UINT32_COUNT));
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

export function createControls(manifest: Manifest, onGenerate: () => void): Controls {
  const c = manifest.controls;
  const prompt = el('textarea', {
    attrs: { id: 'prompt', rows: '3', placeholder: 'Describe a motion. Leave empty for unconditional motion.', 'aria-label': 'Motion prompt' },
  });
  prompt.value = manifest.examples[0] ?? '';
  prompt.addEventListener('keydown', (event) => {
    if (event.key === 'Enter' && (event.ctrlKey || event.metaKey)) {
      event.preventDefault();
      onGenerate();
    }
  });
  // A menu keeps long example lists from pushing the sliders off screen.
  const examples = el('select', { attrs: { id: 'examples', 'aria-label': 'Example prompts' } }, [
    el('option', { text: `Examples (${manifest.examples.length})…`, attrs: { value: '' } }),
    ...manifest.examples.map((text) => el('option', { text, attrs: { value: text } })),
  ]);
  examples.addEventListener('change', () => {
    if (examples.value === '') return;
    prompt.value = examples.value;
    examples.value = '';
    onGenerate();
  });

  const nfe = slider('nfe', 'Steps (NFE)', c.nfe, 1, (v) => String(v));
  const omega = slider('omega', 'Guidance ω', c.omega, c.omega.step ?? 0.5, (v) => v.toFixed(1));
  const seconds = slider('seconds', 'Duration', c.seconds, c.seconds.step ?? 0.1, (v) => `${v.toFixed(1)} s`);
  for (const s of [nfe, omega, seconds]) s.input.addEventListener('change', onGenerate);

  const seed = el('input', {
    attrs: { id: 'seed', type: 'number', min: String(c.seed.min), max: String(c.seed.max), step: '1', value: String(c.seed.default), 'aria-label': 'Seed' },
  });
  seed.addEventListener('change', onGenerate);
  const dice = el('button', { text: '⚄', attrs: { id: 'dice', type: 'button', title: 'Random seed', 'aria-label': 'Random seed' } });
  dice.addEventListener('click', () => {
    seed.value = String(randomSeed(c.seed));
    onGenerate();
  });
  const generate = el('button', { text: 'Generate', attrs: { id: 'generate', type: 'button', title: 'Generate (Ctrl+Enter)' } });
  generate.addEventListener('click', onGenerate);

  const root = el('section', { className: 'controls', attrs: { 'aria-label': 'Controls' } }, [
    el('label', { text: 'Prompt', attrs: { for: 'prompt' } }),
    prompt,
    examples,
    nfe.row,
    omega.row,
    seconds.row,
    el('div', { className: 'control' }, [el('label', { text: 'Seed', attrs: { for: 'seed' } }), seed, dice]),
    el('div', { className: 'actions' }, [generate, el('span', { className: 'hint', text: 'Ctrl+Enter generates; releasing a slider regenerates.' })]),
  ]);

  const read = (): GenerateParams => {
    const seedValue = clampInt(Number(seed.value), c.seed);
    // Show the seed actually used when the typed one was out of range or not a number.
    if (seed.value !== String(seedValue)) seed.value = String(seedValue);
    return {
      prompt: prompt.value,
      nfe: clampInt(Number(nfe.input.value), c.nfe),
      omega: clamp(Number(omega.input.value), c.omega),
      seconds: clamp(Number(seconds.input.value), c.seconds),
      seed: seedValue,
    };
  };
  return {
    root,
    read,
    setNfe(value) {
      nfe.input.value = String(value);
      nfe.sync();
    },
  };
}

function clamp(value: number, range: RangeControl): number {
  return Number.isFinite(value) ? Math.min(range.max, Math.max(range.min, value)) : range.default;
}

function clampInt(value: number, range: RangeControl): number {
  return Math.round(clamp(value, range));
}
