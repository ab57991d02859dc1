/**
 * Where a cold start's wall time goes, thread by thread: one fresh page traced by Chromium from
 * navigation to the first motion drawn, each thread's busy time (the union of its tasks) and the
 * V8 WebAssembly compilation inside them. Durations are wall time of running *or runnable*
 * threads: on a machine with fewer cores than busy threads they add up to more than the window.
 */
import { mkdtempSync, readFileSync, rmSync } from 'node:fs';
import { tmpdir } from 'node:os';
import { join } from 'node:path';

const CATEGORIES = ['devtools.timeline', 'disabled-by-default-devtools.timeline', 'toplevel', 'v8', 'v8.wasm', 'blink.user_timing'];
/** Events that are a thread's unit of work (their union is its busy time). */
const TASKS = new Set(['RunTask', 'ThreadControllerImpl::RunTask', 'ThreadPool_RunTask']);
/** V8's WebAssembly work, reported on its own: lazy (first-call) compilation, tier-up, validation. */
const WASM = { 'wasm.CompileLazy': 'first-call (lazy) compilation', 'wasm.TopTierCompilation': 'optimising (TurboFan) tier-up', 'wasm.ValidateFunctionsStreaming': 'validation while streaming' };

/** Union length of [start, end) intervals, in the same unit. */
export function unionLength(intervals) {
  const sorted = [...intervals].sort((a, b) => a[0] - b[0]);
  let total = 0;
  let [s, e] = [Number.NEGATIVE_INFINITY, Number.NEGATIVE_INFINITY];
  for (const [a, b] of sorted) {
    if (a > e) {
      if (e > s) total += e - s;
      [s, e] = [a, b];
    } else e = Math.max(e, b);
  }
  if (e > s) total += e - s;
  return total;
}

/** The groups of Chromium's threads, in the order the tables show them. */
export const GROUPS = [
  'workers (inference, ORT threads)',
  'page main thread',
  "the page's other threads (V8 compilers, script streaming, compositor)",
  'GPU process (SwiftShader here)',
  'browser process',
  'other',
];

function groupOf(process, thread) {
  if (process === 'Renderer') {
    if (thread === 'DedicatedWorker thread') return GROUPS[0];
    if (thread === 'CrRendererMain') return GROUPS[1];
    return GROUPS[2];
  }
  if (process === 'GPU Process') return GROUPS[3];
  if (process === 'Browser') return GROUPS[4];
  return GROUPS[5];
}

/**
 * Summarises a trace's events between `t0` (µs, navigation start) and `t0 + windowMs`: busy ms per
 * thread group and ms of each WASM compilation kind (union over threads).
 */
export function summariseTrace(events, t0, windowMs) {
  const end = t0 + windowMs * 1000;
  const names = new Map();
  const processes = new Map();
  for (const e of events) {
    if (e.ph === 'M' && e.name === 'thread_name') names.set(`${e.pid}:${e.tid}`, e.args?.name ?? '');
    if (e.ph === 'M' && e.name === 'process_name') processes.set(e.pid, e.args?.name ?? '');
  }
  const busy = new Map();
  const wasm = new Map();
  const add = (map, key, span) => (map.get(key) ?? map.set(key, []).get(key)).push(span);
  for (const e of events) {
    if (e.ph !== 'X' || !(e.dur > 0)) continue;
    const a = Math.max(e.ts, t0);
    const b = Math.min(e.ts + e.dur, end);
    if (b <= a) continue;
    if (TASKS.has(e.name)) add(busy, `${groupOf(processes.get(e.pid) ?? '', names.get(`${e.pid}:${e.tid}`) ?? '')}\t${e.pid}:${e.tid}`, [a, b]);
    if (e.name in WASM) add(wasm, e.name, [a, b]);
  }
  const groups = new Map(GROUPS.map((g) => [g, 0]));
  for (const [key, spans] of busy) {
    const group = key.split('\t')[0];
    groups.set(group, (groups.get(group) ?? 0) + unionLength(spans) / 1000);
  }
  return {
    windowMs,
    threads: [...groups].map(([group, ms]) => ({ group, busyMs: ms })),
    wasm: Object.entries(WASM).map(([event, what]) => ({ event, what, ms: unionLength(wasm.get(event) ?? []) / 1000 })),
  };
}

/** One traced cold start in a fresh context; null when the trace lacks the page's "mlct:drawn" mark. */
export async function traceColdStart(browser, url) {
  const dir = mkdtempSync(join(tmpdir(), 'mlct-trace-'));
  const path = join(dir, 'trace.json');
  const context = await browser.newContext({ viewport: { width: 1280, height: 800 } });
  try {
    const page = await context.newPage();
    await browser.startTracing(page, { path, categories: CATEGORIES });
    await page.goto(url);
    await page.waitForFunction(() => window.mlct?.firstMotionMs() != null, null, { timeout: 120_000 });
    const firstMotionMs = await page.evaluate(() => window.mlct.firstMotionMs());
    await browser.stopTracing();
    const trace = JSON.parse(readFileSync(path, 'utf8'));
    const events = trace.traceEvents ?? trace;
    // The page's mark at the first motion drawn (web/src/ui/screenPath.ts) ties the trace's clock
    // to the page's: its startTime is ms since navigation.
    const drawn = events.find((e) => e.name === 'mlct:drawn' && typeof e.args?.data?.startTime === 'number');
    if (!drawn) return null;
    const windowMs = drawn.args.data.startTime;
    return { firstMotionMs, ...summariseTrace(events, drawn.ts - windowMs * 1000, windowMs) };
  } finally {
    await context.close();
    rmSync(dir, { recursive: true, force: true });
  }
}
