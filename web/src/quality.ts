/**
 * The manifest's `quality` entry (export/mlct_export/quality.py, docs/CONTRACT.md "Quality"): what
 * each NFE and each ω buys, as `mlct bench pairs` measured it on these very model files. The page
 * shows it beside the latency it measures itself; an export without it shows none.
 */

export interface QualityPoint {
  /** Share of generated motions recognised as the asked action, 0..1. */
  readonly share: number;
  /** 95% interval of the share (a bootstrap over pairs). */
  readonly ci: readonly [number, number];
  /** Mean RMS distance between two seeds' latents of one pair. */
  readonly variety: number;
}

export interface QualityEntry {
  readonly measure: string;
  readonly command: string;
  readonly date: string;
  readonly pairs: number;
  readonly seeds: number;
  readonly nfe_sweep: { readonly omega: number; readonly points: readonly (QualityPoint & { readonly nfe: number })[] };
  readonly omega_sweep: { readonly nfe: number; readonly points: readonly (QualityPoint & { readonly omega: number })[] };
}

const isNumber = (v: unknown): v is number => typeof v === 'number' && Number.isFinite(v);

function pointProblems(point: unknown, path: string, key: 'nfe' | 'omega'): string[] {
  const p = point as Record<string, unknown> | null;
  if (typeof p !== 'object' || p === null) return [`${path} must be an object`];
  const problems: string[] = [];
  if (!isNumber(p[key])) problems.push(`${path}.${key} must be a number`);
  if (!isNumber(p.share) || p.share < 0 || p.share > 1) problems.push(`${path}.share must be a number in [0, 1]`);
  const ci = p.ci;
  if (!Array.isArray(ci) || ci.length !== 2 || !ci.every((v) => isNumber(v) && v >= 0 && v <= 1) || (ci[0] as number) > (ci[1] as number)) {
    problems.push(`${path}.ci must be [low, high] within [0, 1]`);
  }
  if (!isNumber(p.variety) || p.variety < 0) problems.push(`${path}.variety must be a number >= 0`);
  return problems;
}

/** Problems of root.quality, by path; none where the export has no quality entry. */
export function qualityProblems(root: Record<string, unknown>): string[] {
  if (!('quality' in root)) return [];
  const q = root.quality as Record<string, unknown> | null;
  if (typeof q !== 'object' || q === null) return ['quality must be an object'];
  const problems: string[] = [];
  for (const key of ['measure', 'command', 'date']) if (typeof q[key] !== 'string') problems.push(`quality.${key} must be a string`);
  for (const key of ['pairs', 'seeds']) if (!isNumber(q[key]) || !Number.isInteger(q[key]) || (q[key] as number) < 1) problems.push(`quality.${key} must be a positive integer`);
  for (const [sweep, fixed, key] of [['nfe_sweep', 'omega', 'nfe'], ['omega_sweep', 'nfe', 'omega']] as const) {
    const s = q[sweep] as Record<string, unknown> | null;
    if (typeof s !== 'object' || s === null) {
      problems.push(`quality.${sweep} must be an object`);
      continue;
    }
    if (!isNumber(s[fixed])) problems.push(`quality.${sweep}.${fixed} must be a number`);
    if (!Array.isArray(s.points) || s.points.length === 0) problems.push(`quality.${sweep}.points must be a non-empty array`);
    else s.points.forEach((p, i) => problems.push(...pointProblems(p, `quality.${sweep}.points[${i}]`, key)));
  }
  return problems;
}

/** "92.9% [89.8–95.7]": a share and its interval as the page writes them. */
export function formatShare(p: QualityPoint): string {
  const pct = (v: number) => (100 * v).toFixed(1);
  return `${pct(p.share)}% [${pct(p.ci[0])}–${pct(p.ci[1])}]`;
}
