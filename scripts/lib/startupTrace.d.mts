/** Types of startupTrace.mjs for the TypeScript tests. */
import type { Browser } from 'playwright-core';

export interface TraceSummary {
  readonly windowMs: number;
  readonly threads: readonly { readonly group: string; readonly busyMs: number }[];
  readonly wasm: readonly { readonly event: string; readonly what: string; readonly ms: number }[];
}

export const GROUPS: readonly string[];
export function unionLength(intervals: readonly (readonly [number, number])[]): number;
export function summariseTrace(events: readonly object[], t0: number, windowMs: number): TraceSummary;
export function traceColdStart(browser: Browser, url: string): Promise<(TraceSummary & { readonly firstMotionMs: number }) | null>;
