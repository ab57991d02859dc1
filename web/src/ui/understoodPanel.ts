/**
 * "Understood as": what the label table made of the prompt the motion on screen came from
 * (text/understanding.ts; the worker sends it with each result, computed from the same embedding
 * whose anchor the denoiser got). The three best-ranked known actions and the chosen style, each with
 * a <meter> of its cosine similarity, listed by that similarity (the number shown; the ranking
 * that chose the action may be a classifier's, so the chosen one is marked, not put first);
 * a notice when the prompt is far from all the model knows,
 * saying what it will make instead; and "What can I type?": every action with its styles.
 */
import type { Manifest } from '../manifest';
import { humanLabel, labelTable, NORMAL_STYLE, type LabelTable, type Scored, type UnderstoodAs } from '../text/understanding';
import { el } from './dom';

export interface UnderstoodPanel {
  readonly root: HTMLElement;
  /** A single motion's understanding; null: an empty prompt (the model ran unconditionally). */
  show(understood: UnderstoodAs | null, unconditional: boolean): void;
  /** Nothing to say about the motion on screen (a timeline of several prompts). */
  clear(text: string): void;
}

/** Styles as the page writes them: "not-confident" -> "not confident", "chimpira" stays. */
const styleLabel = (style: string): string => humanLabel(style);

function meterRow(id: string, name: string, scored: Scored, chosen = false): HTMLElement {
  const value = Math.max(0, Math.min(1, scored.similarity));
  const label = el('label', { className: 'understood-name', text: name, attrs: { for: id } }, chosen ? [el('span', { className: 'understood-chosen', text: ' (chosen)' })] : []);
  const meter = el('meter', {
    attrs: { id, min: '0', max: '1', low: '0.45', high: '0.75', optimum: '1', value: value.toFixed(3), title: `cosine similarity ${scored.similarity.toFixed(2)}` },
  });
  meter.textContent = scored.similarity.toFixed(2);
  return el('li', { className: 'understood-row', attrs: chosen ? { 'data-chosen': 'true' } : {} }, [label, meter, el('span', { className: 'understood-value', text: scored.similarity.toFixed(2), attrs: { 'aria-hidden': 'true' } })]);
}

/** Every action the table knows, human-readable, with its styles ("normal" first) and a caption to try. */
function knownList(table: LabelTable, onTry: (prompt: string) => void): HTMLDetailsElement {
  const menu = el('details', { className: 'known-list', attrs: { id: 'known-list' } });
  const summary = el('summary', { text: `What can I type? (${table.actions.length} actions)` });
  const intro = el('p', {
    className: 'hint',
    text: 'The model learnt these actions, each in the styles listed. Name one in your own words, with a style if you like; a prompt about something else gets the nearest of these.',
  });
  const list = el('ul', { attrs: { 'aria-label': 'Known actions and their styles' } });
  for (const action of table.actions) {
    const pairs = table.groups.filter((g) => g.action === action);
    const styles = pairs.map((g) => g.style).sort((a, b) => Number(b === NORMAL_STYLE) - Number(a === NORMAL_STYLE) || a.localeCompare(b));
    const example = (pairs.find((g) => g.style === NORMAL_STYLE) ?? pairs[0])?.exampleCaption;
    const item = el('li', {}, [el('strong', { text: humanLabel(action) }), document.createTextNode(`: ${styles.map(styleLabel).join(', ')}`)]);
    if (example) {
      const button = el('button', { className: 'try', text: `Try “${example}”`, attrs: { type: 'button' } });
      button.addEventListener('click', () => onTry(example));
      item.append(' ', button);
    }
    list.append(item);
  }
  menu.append(summary, intro, list);
  return menu;
}

export function createUnderstoodPanel(manifest: Manifest, onTry: (prompt: string) => void): UnderstoodPanel {
  // the labels only: the rows stay undecoded on the page (the worker decodes them for understand())
  const table = manifest.understanding ? labelTable(manifest.understanding, manifest.text.embedding_dim, false) : null;
  const heading = el('h2', { text: 'Understood as', attrs: { id: 'understood-heading' } });
  const body = el('div', { attrs: { id: 'understood-body', 'aria-live': 'polite' } }, [el('p', { className: 'hint', text: 'Shown with the first motion.' })]);
  const root = el('section', { className: 'understood-panel', attrs: { id: 'understood', 'aria-labelledby': 'understood-heading' } }, [heading, body]);
  if (!table) {
    body.replaceChildren(el('p', { className: 'hint', text: 'These models have no label table: the prompt goes to the denoiser as it is.' }));
    return { root, show: () => undefined, clear: () => undefined };
  }
  root.append(knownList(table, onTry));
  const list = root.querySelector('#known-list') as HTMLDetailsElement;
  const openList = (): void => {
    list.open = true;
    list.querySelector('summary')?.focus();
  };
  return {
    root,
    show(understood, unconditional) {
      if (unconditional || understood === null) {
        body.replaceChildren(el('p', { className: 'hint', text: 'Empty prompt: no action asked for, so the model moves as it likes (unconditional motion).' }));
        return;
      }
      const best = understood.actions[0]?.label ?? '';
      const style = understood.style.label;
      // Highest similarity first; equal ones keep the ranking's order (a stable sort).
      const shown = understood.actions.map((action, rank) => ({ action, chosen: rank === 0 })).sort((a, b) => b.action.similarity - a.action.similarity);
      const what = el('p', {
        className: 'hint',
        attrs: { id: 'understood-what' },
        text: 'Cosine similarity of the prompt to each nearest known action and to the chosen style (1: the same meaning), highest first. The motion follows the chosen action.',
      });
      const actions = el('ul', { className: 'understood-list', attrs: { 'aria-label': 'Nearest known actions, by similarity' } },
        shown.map(({ action, chosen }, i) => meterRow(`understood-action-${i}`, humanLabel(action.label), action, chosen)));
      const styles = el('ul', { className: 'understood-list', attrs: { 'aria-label': 'Chosen style' } }, [meterRow('understood-style', `style: ${styleLabel(style)}`, understood.style)]);
      const parts: HTMLElement[] = [what, actions, styles];
      if (!understood.known) {
        const link = el('button', { className: 'link', text: 'What can I type?', attrs: { type: 'button' } });
        link.addEventListener('click', openList);
        parts.unshift(
          el('div', { className: 'notice warning', attrs: { id: 'understood-far', role: 'note' } }, [
            el('p', {
              text: `This prompt is far from everything the model knows (similarity ${understood.similarity.toFixed(2)}). It will make the closest known: ${humanLabel(best)}, ${styleLabel(style)}. `,
            }, [link]),
          ]),
        );
      }
      body.replaceChildren(...parts);
    },
    clear(text) {
      body.replaceChildren(el('p', { className: 'hint', text }));
    },
  };
}
