/**
 * One line per notice, keyed so a repeated condition replaces its old line
 * instead of stacking up (e.g. a new truncation notice per generation).
 */
import { el } from './dom';

export type NoticeLevel = 'info' | 'warning' | 'error';

export interface Notices {
  readonly root: HTMLElement;
  set(key: string, level: NoticeLevel, text: string): void;
  clear(key: string): void;
}

export function createNotices(): Notices {
  const root = el('div', { className: 'notices', attrs: { id: 'notices', role: 'status', 'aria-live': 'polite' } });
  const lines = new Map<string, HTMLElement>();
  return {
    root,
    set(key, level, text) {
      const line = el('p', { className: `notice ${level}`, text, attrs: { 'data-notice': key } });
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
