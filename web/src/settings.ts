/**
 * Runtime settings from the page URL, so a benchmark or a curious user can pin
 * them: ?threads=2, ?backend=wasm|webgpu|auto, ?stall=15 (seconds without data before a model
 * download is tried again). Default threads: cores - 1, from 1 to 4. Anything else is rejected loudly.
 */
import { STALL_TIMEOUT_MS } from './assets';
import type { BackendChoice } from './runtime/session';

export interface PageSettings {
  readonly threads: number;
  readonly backend: BackendChoice;
  /** A model download that sends nothing for this long is aborted and tried again. */
  readonly stallMs: number;
}

/** Past 4 threads these small models gain nothing and the page competes with rendering. */
const MAX_DEFAULT_THREADS = 4;
/**
 * Cores left to the page's main thread (rendering, input). Measured on a 2-core machine
 * (bench/web.md): 2 ORT threads were slower than 1 at every NFE, in the browser and in
 * Python alike, because the threads then fight the renderer for the cores.
 */
const CORES_FOR_THE_PAGE = 1;

export function readSettings(search: string, hardwareConcurrency: number): PageSettings {
  const params = new URLSearchParams(search);
  const threadsText = params.get('threads');
  const threads = threadsText === null
    ? Math.max(1, Math.min(MAX_DEFAULT_THREADS, (hardwareConcurrency || 1) - CORES_FOR_THE_PAGE))
    : Number(threadsText);
  if (!Number.isInteger(threads) || threads < 1 || threads > 64) {
    throw new Error(`?threads= must be a whole number from 1 to 64, got "${threadsText}"`);
  }
  const backend = params.get('backend') ?? 'auto';
  if (backend !== 'auto' && backend !== 'wasm' && backend !== 'webgpu') {
    throw new Error(`?backend= must be auto, wasm or webgpu, got "${backend}"`);
  }
  const stallText = params.get('stall');
  const stall = stallText === null ? STALL_TIMEOUT_MS / 1000 : Number(stallText);
  if (!Number.isFinite(stall) || stall < 1 || stall > 600) {
    throw new Error(`?stall= must be a number of seconds from 1 to 600, got "${stallText}"`);
  }
  return { threads, backend, stallMs: stall * 1000 };
}
