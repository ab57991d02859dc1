/**
 * Latency of the last generation by stage, plus the latency-vs-NFE chart for
 * the current prompt. Every latency shown was measured in this browser; beside it, the
 * quality each NFE and ω buys, measured offline on these model files (manifest.quality).
 */
import type { StageTimings, SweepPoint } from '../protocol';
import { formatShare, type QualityEntry } from '../quality';
import { el, formatMs } from './dom';
import { renderLatencyChart } from './latencyChart';

export interface LatencyPanel {
  readonly root: HTMLElement;
  /** Shows one generation; `roundTripMs` is measured on the page, messaging included (null: not meaningful). */
  show(prompt: string, nfe: number, timings: StageTimings, roundTripMs: number | null, cleanupMs?: number | null): void;
  /** Shows a timeline: each segment's worker total, the join and clean-up on the page, and the whole. */
  showTimeline(timeline: TimelineTimings): void;
  /** After the clean-up box changed: its new cost on the motion shown (null: off). */
  setCleanup(cleanupMs: number | null): void;
  showSweep(prompt: string, points: readonly SweepPoint[]): void;
  /** While a measurement runs, the button says so and is marked busy. */
  setMeasuring(on: boolean): void;
}

export interface TimelineTimings {
  /** Worker total per segment, text encoding included. */
  readonly segmentsMs: readonly number[];
  readonly joinMs: number;
  /** null: the clean-up is off. */
  readonly cleanupMs: number | null;
  /** From the first request to the joined motion on the page. */
  readonly pageMs: number | null;
}

export function samplingMs(t: StageTimings): number {
  return t.stepsMs.reduce((sum, ms) => sum + ms, 0) + t.decodeMs;
}

/** The quality tables: one row per measured NFE (at its ω) and per measured ω (at its NFE). */
function qualitySection(quality: QualityEntry | null): HTMLElement {
  if (!quality) {
    return el('p', { className: 'quality-note', attrs: { id: 'quality-note' }, text: 'No quality measured for these model files yet (mlct bench pairs, then mlct export --only quality).' });
  }
  const table = (id: string, head: string, rows: readonly [string, { share: number; ci: readonly [number, number]; variety: number }][]) =>
    el('table', { className: 'latency quality', attrs: { id } }, [
      el('tr', {}, [el('th', { text: head }), el('th', { text: 'shows the asked action' }), el('th', { text: 'variety' })]),
      ...rows.map(([label, p]) => el('tr', { attrs: { 'data-setting': label } }, [el('th', { text: label }), el('td', { text: formatShare(p) }), el('td', { text: p.variety.toFixed(3) })])),
    ]);
  const { nfe_sweep: nfe, omega_sweep: omega } = quality;
  return el('div', { className: 'quality-section' }, [
    el('h3', { text: 'What a step and guidance buy (measured offline)' }),
    table('quality-nfe', `NFE (at ω ${nfe.omega})`, nfe.points.map((p) => [String(p.nfe), p])),
    table('quality-omega', `ω (at NFE ${omega.nfe})`, omega.points.map((p) => [String(p.omega), p])),
    el('p', {
      className: 'quality-note',
      attrs: { id: 'quality-note' },
      text: `Share of generated motions the motion recogniser reads as the asked action, with its 95% interval: ${quality.pairs} (action, style) pairs × ${quality.seeds} seeds, cleaned (${quality.command}, ${quality.date}). Variety: how far two seeds' motions lie apart.`,
    }),
  ]);
}

export function createLatencyPanel(nfeMin: number, nfeMax: number, onMeasure: () => void, quality: QualityEntry | null = null): LatencyPanel {
  const table = el('table', { className: 'latency', attrs: { id: 'latency-table' } });
  const chart = document.createElementNS('http://www.w3.org/2000/svg', 'svg');
  chart.id = 'latency-chart';
  chart.setAttribute('role', 'img');
  chart.setAttribute('aria-label', 'Latency against NFE');
  const measureLabel = `Measure NFE ${nfeMin}–${nfeMax}`;
  const measure = el('button', { text: measureLabel, attrs: { id: 'measure', type: 'button' } });
  measure.addEventListener('click', onMeasure);
  const root = el('section', { className: 'latency-panel', attrs: { 'aria-label': 'Latency' } }, [
    el('h2', { text: 'Latency' }),
    table,
    el('h3', { text: quality ? 'Sampling + decoding vs NFE (this prompt), and what each NFE buys' : 'Sampling + decoding vs NFE (this prompt)' }),
    chart,
    measure,
    qualitySection(quality),
  ]);

  let chartPrompt: string | null = null;
  const sampling = new Map<number, number>();
  let textMs: number | null = null;
  const forPrompt = (prompt: string) => {
    if (prompt === chartPrompt) return;
    chartPrompt = prompt;
    sampling.clear();
    textMs = null;
  };
  const redraw = () => renderLatencyChart(chart, { nfeMin, nfeMax, sampling, textMs, quality: quality?.nfe_sweep ?? null });
  redraw();

  const row = (stage: string, label: string, value: string) =>
    el('tr', { attrs: { 'data-stage': stage } }, [el('th', { text: label }), el('td', { text: value })]);

  return {
    root,
    show(prompt, nfe, t, roundTripMs, cleanupMs = null) {
      const cached = t.textCached ? 'cached' : null;
      table.replaceChildren(
        row('encode', 'Text encoding', cached ?? (t.textPrecomputed ? 'precomputed' : formatMs(t.encodeMs))),
        row('cluster', 'Clustering', cached ?? formatMs(t.clusterMs)),
        ...t.stepsMs.map((ms, k) => row(`step-${k + 1}`, `Denoiser step ${k + 1}`, formatMs(ms))),
        row('decode', 'Decoding', formatMs(t.decodeMs)),
        row('total', 'Total (worker)', formatMs(t.totalMs)),
        row('round-trip', 'Total (page, with messaging)', roundTripMs === null ? 'n/a (sent while loading)' : formatMs(roundTripMs)),
        row('cleanup', 'Clean-up (page)', cleanupMs === null ? 'off' : formatMs(cleanupMs)),
      );
      forPrompt(prompt);
      sampling.set(nfe, samplingMs(t));
      if (!t.textCached && !t.textPrecomputed) textMs = t.encodeMs + t.clusterMs;
      redraw();
    },
    setCleanup(cleanupMs) {
      const cell = table.querySelector('tr[data-stage="cleanup"] td');
      if (cell) cell.textContent = cleanupMs === null ? 'off' : formatMs(cleanupMs);
    },
    showTimeline(tl) {
      const workers = tl.segmentsMs.reduce((a, b) => a + b, 0);
      table.replaceChildren(
        ...tl.segmentsMs.map((ms, k) => row(`segment-${k + 1}`, `Segment ${k + 1} (worker)`, formatMs(ms))),
        row('segments', 'Segments (worker, all)', formatMs(workers)),
        row('join', 'Join (page)', formatMs(tl.joinMs)),
        row('cleanup', 'Clean-up (page)', tl.cleanupMs === null ? 'off' : formatMs(tl.cleanupMs)),
        row('timeline-total', 'Total (page, with messaging)', tl.pageMs === null ? 'n/a (sent while loading)' : formatMs(tl.pageMs)),
      );
    },
    showSweep(prompt, points) {
      forPrompt(prompt);
      for (const p of points) sampling.set(p.nfe, samplingMs(p.timings));
      const last = points[points.length - 1];
      if (last) textMs = last.timings.encodeMs + last.timings.clusterMs;
      redraw();
    },
    setMeasuring(on) {
      measure.textContent = on ? 'Measuring…' : measureLabel;
      measure.setAttribute('aria-busy', String(on));
    },
  };
}
