/**
 * Model download panel: one bar for all files (bytes, rate, time left) and one row per
 * file with its step (waiting, bytes, retrying, checking, preparing, ready). The page's
 * status line only hears the phase changes, so a screen reader is not read every 2 %.
 */
import type { FileStage } from '../protocol';
import { el } from './dom';

export interface LoadProgress {
  readonly root: HTMLElement;
  progress(file: string, loadedBytes: number): void;
  stage(file: string, stage: FileStage, note?: string): void;
  /** Marks the files at fault (the others keep their state, for the retry). */
  failed(files: ReadonlySet<string>): void;
  /** A retry starts: failed files go back to waiting. */
  restart(): void;
  /** One line for the status bar: the phase, the bytes and the time left. */
  summary(): string;
}

type RowState = FileStage | 'waiting' | 'downloading' | 'failed';

interface Row {
  readonly file: string;
  readonly bytes: number;
  loaded: number;
  state: RowState;
  note: string;
  readonly bar: HTMLProgressElement;
  readonly text: HTMLElement;
  readonly item: HTMLElement;
}

const MB = 1e6;
export const formatMB = (bytes: number): string => `${(bytes / MB).toFixed(1)} MB`;

/** "about 8 s left", "about 2 min left"; null while the rate is not yet known. */
export function timeLeft(remainingBytes: number, bytesPerSecond: number): string | null {
  if (!(bytesPerSecond > 0)) return null;
  const seconds = remainingBytes / bytesPerSecond;
  if (seconds < 1) return 'under a second left';
  if (seconds < 90) return `about ${Math.ceil(seconds)} s left`;
  return `about ${Math.round(seconds / 60)} min left`;
}

/** Rows whose bytes count as done: they no longer need the network. */
const HAS_ALL_BYTES: ReadonlySet<RowState> = new Set<RowState>(['cached', 'checking', 'building', 'ready']);

export function createLoadProgress(files: readonly { readonly file: string; readonly bytes: number }[], now = () => performance.now()): LoadProgress {
  const total = files.reduce((sum, f) => sum + f.bytes, 0);
  const overall = el('progress', { attrs: { id: 'load-overall', max: String(total), value: '0', 'aria-label': 'All model files' } });
  const overallText = el('span', { attrs: { id: 'load-summary' } });
  const rows = new Map<string, Row>();
  const list = el('ul', { attrs: { id: 'load-files' } });
  for (const { file, bytes } of files) {
    const bar = el('progress', { attrs: { max: String(bytes), value: '0', 'aria-label': file } });
    const text = el('span', { className: 'file-state' });
    const item = el('li', { attrs: { 'data-file': file } }, [el('span', { className: 'file-name', text: file }), bar, text]);
    list.append(item);
    rows.set(file, { file, bytes, loaded: 0, state: 'waiting', note: '', bar, text, item });
  }
  const root = el('section', { attrs: { id: 'load-progress', 'aria-label': 'Model download' } }, [
    el('div', { className: 'load-overall' }, [overall, overallText]),
    list,
  ]);
  /** Network bytes since the first one arrived, for the rate (cached files do not count). */
  let firstByteAt: number | null = null;
  let networkBytes = 0;

  const describe = (r: Row): string => {
    switch (r.state) {
      case 'waiting': return 'waiting';
      // After a retry the note stays, so a stall is not forgotten once bytes flow again.
      case 'downloading': return `${formatMB(r.loaded)} of ${formatMB(r.bytes)}${r.note ? `, ${r.note}` : ''}`;
      case 'retrying': return `stalled, retrying: ${r.note}`;
      case 'cached': return 'from cache';
      case 'checking': return 'checking (sha256)';
      case 'building': return 'preparing';
      case 'ready': return 'ready';
      case 'failed': return 'failed (see the message above)';
    }
  };
  const doneBytes = () => [...rows.values()].reduce((sum, r) => sum + (HAS_ALL_BYTES.has(r.state) ? r.bytes : Math.min(r.loaded, r.bytes)), 0);
  const summary = (): string => {
    const all = [...rows.values()];
    const ready = all.filter((r) => r.state === 'ready').length;
    if (all.some((r) => r.state === 'failed')) return `Models not loaded: ${all.filter((r) => r.state === 'failed').length} of ${all.length} files failed.`;
    const done = doneBytes();
    if (done >= total) return `All ${formatMB(total)} in; preparing the models (${ready} of ${all.length} ready)…`;
    const elapsed = firstByteAt === null ? 0 : (now() - firstByteAt) / 1000;
    const rate = elapsed > 1 ? networkBytes / elapsed : 0;
    const left = timeLeft(total - done, rate);
    const speed = rate > 0 ? `, ${formatMB(rate)}/s` : '';
    return `Loading the models: ${formatMB(done)} of ${formatMB(total)} (${Math.floor((100 * done) / total)} %${speed})${left ? `, ${left}` : ''}.`;
  };
  const render = (r: Row) => {
    r.bar.value = HAS_ALL_BYTES.has(r.state) ? r.bytes : r.loaded;
    r.text.textContent = describe(r);
    r.item.dataset.stage = r.state;
    overall.value = doneBytes();
    overallText.textContent = summary();
  };
  for (const r of rows.values()) render(r);

  return {
    root,
    progress(file, loadedBytes) {
      const r = rows.get(file);
      if (!r) return;
      firstByteAt ??= now();
      networkBytes += Math.max(0, loadedBytes - r.loaded);
      r.loaded = loadedBytes;
      if (r.state === 'waiting' || r.state === 'retrying') r.state = 'downloading';
      render(r);
    },
    stage(file, stage, note = '') {
      const r = rows.get(file);
      if (!r) return;
      r.state = stage;
      if (stage === 'retrying' || stage === 'ready' || stage === 'cached') r.note = note;
      render(r);
    },
    failed(files) {
      for (const r of rows.values()) {
        if (files.has(r.file)) r.state = 'failed';
        render(r);
      }
    },
    restart() {
      for (const r of rows.values()) {
        if (r.state !== 'failed') continue;
        r.state = 'waiting';
        r.loaded = 0;
        r.note = '';
        render(r);
      }
    },
    summary,
  };
}
