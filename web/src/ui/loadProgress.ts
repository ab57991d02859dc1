/**
 * Model download panel: one bar for all files (bytes, rate, time left) and one row per
 * file with its step (waiting, bytes, retrying, checking, preparing, ready). The page's
 * status line only hears the phase changes, so a screen reader is not read every 2 %.
 * The rate and the time left come from the bytes of the last RATE_WINDOW_MS, so a connection
 * that slows down or stops shows it at once ("stalled" once nothing arrives for STALLED_MS).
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
  /** Stops the clock that updates the rate while no bytes arrive (the panel is done with). */
  stop(): void;
}

/** stopped: the load failed elsewhere before this file's model was built (Retry goes on with it). */
type RowState = FileStage | 'waiting' | 'downloading' | 'failed' | 'stopped';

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

/** The rate is that of the bytes received in this last span of time. */
export const RATE_WINDOW_MS = 5000;
/** No byte for this long while files still download: the summary says "stalled" instead of a rate. */
export const STALLED_MS = 3000;
/** How often the summary is redrawn without news, so a stall shows while no event comes. */
const TICK_MS = 1000;

/**
 * Bytes per second over the last `windowMs` (samples: { at: ms, bytes: total so far }, in time
 * order), counted from the last sample at or before the window's start (else from the first
 * byte); 0 (unknown) before a second of data.
 */
export function recentRate(samples: readonly { readonly at: number; readonly bytes: number }[], now: number, windowMs = RATE_WINDOW_MS): number {
  const first = samples[0];
  const last = samples[samples.length - 1];
  if (!first || !last || now - first.at < 1000) return 0;
  const start = now - windowMs;
  let base = 0;
  let since = first.at;
  for (const sample of samples) {
    if (sample.at > start) break;
    base = sample.bytes;
    since = start;
  }
  return (last.bytes - base) / ((now - since) / 1000);
}

/** Rows whose bytes count as done: they no longer need the network. */
const HAS_ALL_BYTES: ReadonlySet<RowState> = new Set<RowState>(['cached', 'checking', 'building', 'ready']);

/**
 * `files` get a row each; `otherFiles` (the tokenizer's) load without one but count in
 * "N of M files failed".
 */
export function createLoadProgress(
  files: readonly { readonly file: string; readonly bytes: number }[],
  now = () => performance.now(),
  otherFiles: readonly string[] = [],
): LoadProgress {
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
  /** Network bytes received so far, sampled at each progress event (cached files do not count). */
  let networkBytes = 0;
  let samples: { at: number; bytes: number }[] = [];
  /** Files without a row that failed (the tokenizer's). */
  const otherFailed = new Set<string>();
  /** The load failed (a file, the worker or the runtime); Retry clears it. */
  let loadFailed = false;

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
      case 'stopped': return 'stopped: Retry loads it';
    }
  };
  const doneBytes = () => [...rows.values()].reduce((sum, r) => sum + (HAS_ALL_BYTES.has(r.state) ? r.bytes : Math.min(r.loaded, r.bytes)), 0);
  const summary = (): string => {
    const all = [...rows.values()];
    const ready = all.filter((r) => r.state === 'ready').length;
    const failed = all.filter((r) => r.state === 'failed').length + otherFailed.size;
    if (failed > 0) return `Models not loaded: ${failed} of ${all.length + otherFiles.length} files failed.`;
    if (loadFailed) return 'Models not loaded (see the message above).';
    const done = doneBytes();
    if (done >= total) return `All ${formatMB(total)} in; preparing the models (${ready} of ${all.length} ready)…`;
    const at = now();
    const head = `Loading the models: ${formatMB(done)} of ${formatMB(total)} (${Math.floor((100 * done) / total)} %`;
    const lastByteAt = samples[samples.length - 1]?.at;
    const downloading = all.some((r) => r.state === 'downloading' || r.state === 'retrying');
    if (lastByteAt !== undefined && downloading && at - lastByteAt >= STALLED_MS) {
      return `${head}), stalled: nothing arrived for ${Math.floor((at - lastByteAt) / 1000)} s.`;
    }
    const rate = recentRate(samples, at);
    const left = timeLeft(total - done, rate);
    const speed = rate > 0 ? `, ${formatMB(rate)}/s` : '';
    return `${head}${speed})${left ? `, ${left}` : ''}.`;
  };
  const render = (r: Row) => {
    r.bar.value = HAS_ALL_BYTES.has(r.state) ? r.bytes : r.loaded;
    r.text.textContent = describe(r);
    r.item.dataset.stage = r.state;
    overall.value = doneBytes();
    overallText.textContent = summary();
  };
  for (const r of rows.values()) render(r);
  const clock = setInterval(() => {
    if (!root.isConnected && samples.length > 0) clearInterval(clock);
    else overallText.textContent = summary();
  }, TICK_MS);

  return {
    root,
    progress(file, loadedBytes) {
      const r = rows.get(file);
      if (!r) return;
      const at = now();
      networkBytes += Math.max(0, loadedBytes - r.loaded);
      samples.push({ at, bytes: networkBytes });
      // One sample before the window is kept: the bytes since it count.
      const from = samples.findIndex((sample) => sample.at >= at - RATE_WINDOW_MS);
      if (from > 1) samples = samples.slice(from - 1);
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
      loadFailed = true;
      for (const file of files) if (!rows.has(file) && otherFiles.includes(file)) otherFailed.add(file);
      for (const r of rows.values()) {
        if (files.has(r.file)) r.state = 'failed';
        else if (r.state !== 'ready') r.state = 'stopped';
        render(r);
      }
    },
    restart() {
      otherFailed.clear();
      loadFailed = false;
      // The rate starts again with the new tries' bytes.
      samples = [];
      for (const r of rows.values()) {
        if (r.state !== 'failed' && r.state !== 'stopped') continue;
        r.state = 'waiting';
        r.loaded = 0;
        r.note = '';
        render(r);
      }
    },
    summary,
    stop: () => clearInterval(clock),
  };
}
