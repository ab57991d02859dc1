/**
 * SVG chart of sampling + decoding latency against NFE for the current prompt,
 * with the prompt's text-encoding time as a dashed line: text encoding does
 * not depend on NFE, so it is drawn once instead of being folded into each point.
 * Where the manifest has it, the measured quality per NFE (quality.ts) is drawn on a
 * right-hand axis of its own (0-100 %), with its 95% intervals, so a step's cost and
 * what it buys are read off one chart.
 */
import { formatShare, type QualityEntry } from '../quality';
import { formatMs } from './dom';

const SVG_NS = 'http://www.w3.org/2000/svg';
const WIDTH = 320;
const HEIGHT = 150;
const PAD = { left: 40, right: 34, top: 10, bottom: 26 };

export interface ChartData {
  readonly nfeMin: number;
  readonly nfeMax: number;
  /** NFE -> denoiser steps + decoder, ms. */
  readonly sampling: ReadonlyMap<number, number>;
  /** Text encoder + cluster model for this prompt, ms; null until measured uncached. */
  readonly textMs: number | null;
  /** Measured offline for these model files (manifest.quality.nfe_sweep); null: none shipped. */
  readonly quality?: QualityEntry['nfe_sweep'] | null;
}

function svg<K extends keyof SVGElementTagNameMap>(tag: K, attrs: Record<string, string | number>, text?: string): SVGElementTagNameMap[K] {
  const node = document.createElementNS(SVG_NS, tag);
  for (const [name, value] of Object.entries(attrs)) node.setAttribute(name, String(value));
  if (text !== undefined) node.textContent = text;
  return node;
}

/** A round axis maximum at or above `value` (1, 2, 5 x 10^k). */
export function niceCeiling(value: number): number {
  if (!(value > 0)) return 1;
  const power = 10 ** Math.floor(Math.log10(value));
  for (const factor of [1, 2, 5, 10]) if (factor * power >= value) return factor * power;
  return 10 * power;
}

export function renderLatencyChart(target: SVGSVGElement, data: ChartData): void {
  target.replaceChildren();
  target.setAttribute('viewBox', `0 0 ${WIDTH} ${HEIGHT}`);
  const plotW = WIDTH - PAD.left - PAD.right;
  const plotH = HEIGHT - PAD.top - PAD.bottom;
  const yMax = niceCeiling(Math.max(data.textMs ?? 0, ...data.sampling.values(), 1) * 1.1);
  const span = Math.max(1, data.nfeMax - data.nfeMin);
  const x = (nfe: number) => PAD.left + ((nfe - data.nfeMin) / span) * plotW;
  const y = (ms: number) => PAD.top + plotH - (ms / yMax) * plotH;

  target.append(svg('line', { x1: PAD.left, y1: y(0), x2: PAD.left + plotW, y2: y(0), class: 'axis' }));
  target.append(svg('line', { x1: PAD.left, y1: PAD.top, x2: PAD.left, y2: y(0), class: 'axis' }));
  for (let nfe = data.nfeMin; nfe <= data.nfeMax; nfe++) {
    target.append(svg('text', { x: x(nfe), y: HEIGHT - 12, class: 'tick', 'text-anchor': 'middle' }, String(nfe)));
  }
  target.append(svg('text', { x: PAD.left + plotW / 2, y: HEIGHT - 1, class: 'label', 'text-anchor': 'middle' }, 'NFE'));
  for (const ms of [0, yMax / 2, yMax]) {
    target.append(svg('text', { x: PAD.left - 4, y: y(ms) + 3, class: 'tick', 'text-anchor': 'end' }, String(Math.round(ms))));
  }
  target.append(svg('text', { x: 4, y: PAD.top + 8, class: 'label' }, 'ms'));

  if (data.textMs !== null) {
    target.append(svg('line', { x1: PAD.left, y1: y(data.textMs), x2: PAD.left + plotW, y2: y(data.textMs), class: 'text-line' }));
    target.append(svg('text', { x: PAD.left + plotW, y: y(data.textMs) - 3, class: 'tick', 'text-anchor': 'end' }, `text ${formatMs(data.textMs)}`));
  }
  if (data.quality) drawQuality(target, data.quality, x, plotH);
  const points = [...data.sampling.entries()].sort(([a], [b]) => a - b);
  if (points.length > 1) {
    target.append(svg('polyline', { points: points.map(([n, ms]) => `${x(n)},${y(ms)}`).join(' '), class: 'series' }));
  }
  for (const [nfe, ms] of points) {
    const dot = svg('circle', { cx: x(nfe), cy: y(ms), r: 3, class: 'point', 'data-nfe': nfe, 'data-ms': ms.toFixed(3) });
    dot.append(svg('title', {}, `NFE ${nfe}: ${formatMs(ms)} sampling + decoding`));
    target.append(dot);
  }
}

/** The quality series: share performed per NFE on the right-hand axis, each with its interval. */
function drawQuality(target: SVGSVGElement, sweep: NonNullable<ChartData['quality']>, x: (nfe: number) => number, plotH: number): void {
  const right = WIDTH - PAD.right;
  const y = (share: number) => PAD.top + plotH - share * plotH;
  target.append(svg('line', { x1: right, y1: PAD.top, x2: right, y2: y(0), class: 'axis' }));
  for (const share of [0, 0.5, 1]) {
    target.append(svg('text', { x: right + 4, y: y(share) + 3, class: 'tick quality-tick' }, `${share * 100}%`));
  }
  const points = [...sweep.points].sort((a, b) => a.nfe - b.nfe);
  if (points.length > 1) {
    target.append(svg('polyline', { points: points.map((p) => `${x(p.nfe)},${y(p.share)}`).join(' '), class: 'quality-series' }));
  }
  for (const p of points) {
    target.append(svg('line', { x1: x(p.nfe), y1: y(p.ci[0]), x2: x(p.nfe), y2: y(p.ci[1]), class: 'quality-ci' }));
    const mark = svg('rect', { x: x(p.nfe) - 3, y: y(p.share) - 3, width: 6, height: 6, class: 'quality-point', 'data-nfe': p.nfe, 'data-share': p.share });
    mark.append(svg('title', {}, `NFE ${p.nfe} (ω ${sweep.omega}): ${formatShare(p)} of motions show the asked action`));
    target.append(mark);
  }
}
