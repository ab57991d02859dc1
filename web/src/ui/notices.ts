/**
 * One line per notice, keyed so a repeated condition replaces its old line
 * instead of stacking up (e.g. a new truncation notice per generation). A notice
 * may list items (every bad file of a load) and offer one action (Retry).
 */
import { el } from './dom';

export type NoticeLevel = 'info' | 'warning' | 'error';

export interface NoticeExtras {
  readonly items?: readonly string[];
  readonly action?: { readonly label: string; readonly run: () => void };
}

export interface Notices {
  readonly root: HTMLElement;
  set(key: string, level: NoticeLevel, text: string, extras?: NoticeExtras): void;
  clear(key: string): void;
}

export function createNotices(): Notices {
  const root = el('div', { className: 'notices', attrs: { id: 'notices', role: 'status', 'aria-live': 'polite' } });
  const lines = new Map<string, HTMLElement>();
  return {
    root,
    set(key, level, text, extras = {}) {
      const line = el('div', { className: `notice ${level}`, attrs: { 'data-notice': key } }, [el('p', { text })]);
      if (extras.items?.length) line.append(el('ul', {}, extras.items.map((item) => el('li', { text: item }))));
      if (extras.action) {
        const { label, run } = extras.action;
        const button = el('button', { text: label, attrs: { type: 'button', 'data-action': key } });
        button.addEventListener('click', run);
        line.append(button);
      }
      const old = lines.get(key);
      if (old) old.replaceWith(line);
      else root.append(line);
      lines.set(key, line);
    },
    clear(key) {
      lines.get(key)?.remove();
      lines.delete(key);
    },
  };
}
