#!/usr/bin/env node
/**
 * `node scripts/bench-cleanup.mjs [--repeats 500] [--pages 10]`: the browser clean-up's
 * (web/src/motion/cleanup.ts) time for the longest motion, 196 frames (9.8 s). Where the page runs
 * it: on the main thread of a page in headless Chromium (the harness's flags, cross-origin isolated
 * as the site is, so performance.now() has 5 us steps), with float32 joints as the worker hands them
 * over. Per fresh page (a new browser context each) the first five calls are timed one by one: the
 * page cleans each motion once, so the first call is what a user waits for. Twice: on a cold page
 * (V8 has compiled nothing yet) and after web/src/motion/cleanupWarmUp.ts's warmUpCleanup(), which
 * the page runs while its models load (its own cost is timed too). Then, on one page, the warmed-up
 * time (50 calls untimed first). The same in Node's V8 for comparison. The input is the generated
 * walk of tests/vectors/cleanup.json played forwards and backwards to 196 frames.
 * Writes bench/physics_ts.json; `mlct bench physics` copies it into bench/physics.{json,md}.
 */
import { mkdirSync, mkdtempSync, readdirSync, readFileSync, rmSync, writeFileSync } from 'node:fs';
import { benchHeader } from './lib/benchHeader.mjs';
import { cpus, loadavg, tmpdir } from 'node:os';
import { dirname, join, relative, resolve } from 'node:path';
import { pathToFileURL } from 'node:url';
import ts from 'typescript';
import { chromiumProblem, launchChromium, REPO } from './lib/harness.mjs';

const FRAMES = 196;
const WARM_UP = 50;
const CALLS_PER_PAGE = 5;
const ORIGIN = 'http://localhost:7357'; // intercepted, never served: a secure context, so the headers isolate it

function option(name, fallback) {
  const i = process.argv.indexOf(`--${name}`);
  return i >= 0 ? process.argv[i + 1] : fallback;
}
const repeats = Number(option('repeats', '500'));
const pages = Number(option('pages', '10'));
const out = resolve(REPO, option('out', 'bench/physics_ts.json'));
if (!Number.isInteger(repeats) || repeats < 10) throw new Error(`--repeats must be an integer >= 10, got ${option('repeats')}`);
if (!Number.isInteger(pages) || pages < 1) throw new Error(`--pages must be a positive integer, got ${option('pages')}`);

/**
 * Every TS module of web/src/motion/ (its folders too) compiled as it is, its relative imports
 * as '….js': path below web/src/motion/ -> JavaScript. Served as they are, not bundled, so the
 * warm-up and the timed calls share one instance of each module, as on the page.
 */
function compiledTree(root = join(REPO, 'web/src/motion')) {
  const files = new Map();
  const walk = (dir) => {
    for (const entry of readdirSync(dir, { withFileTypes: true })) {
      const path = join(dir, entry.name);
      if (entry.isDirectory()) walk(path);
      else if (entry.name.endsWith('.ts')) {
        const { outputText } = ts.transpileModule(readFileSync(path, 'utf8'), {
          compilerOptions: { target: ts.ScriptTarget.ES2022, module: ts.ModuleKind.ESNext },
        });
        files.set(relative(root, path).replace(/\.ts$/, '.js'), outputText.replace(/from '(\.\.?\/[^']+)';/g, "from '$1.js';"));
      }
    }
  };
  walk(root);
  return files;
}

function longWalk(stride) {
  const vector = JSON.parse(readFileSync(join(REPO, 'tests/vectors/cleanup.json'), 'utf8'));
  const walk = vector.cases.find((c) => c.name === 'walk');
  const joints = new Float32Array(FRAMES * stride);
  for (let t = 0; t < FRAMES; t++) {
    const i = t % walk.frames;
    const from = Math.floor(t / walk.frames) % 2 === 0 ? i : walk.frames - 1 - i;
    joints.set(walk.joints.slice(from * stride, (from + 1) * stride), t * stride);
  }
  return joints;
}

const quantile = (sorted, q) => sorted[Math.min(sorted.length - 1, Math.floor(q * sorted.length))];
const median = (values) => {
  const s = [...values].sort((a, b) => a - b);
  const m = s.length >> 1;
  return s.length % 2 ? s[m] : (s[m - 1] + s[m]) / 2;
};

/** Runs inside the page (and in Node): the first calls one by one, or warm-up then repeats. */
function measure(cleanupMotion, joints, frames, mode, warmUp, repeats, calls) {
  const time = () => {
    const start = performance.now();
    const cleaned = cleanupMotion(joints, frames);
    const ms = performance.now() - start;
    if (cleaned.length !== joints.length) throw new Error('the clean-up changed the motion length');
    return ms;
  };
  if (mode === 'first') return Array.from({ length: calls }, time);
  if (mode === 'warmed') {
    // warmUp is the page's warmUpCleanup, each call a task of its own as on the page, each timed
    const costs = [];
    const done = warmUp((run) => setTimeout(() => {
      const start = performance.now();
      run();
      costs.push(performance.now() - start);
    }, 0));
    return done.then(() => ({ warm_up_ms: costs, calls: Array.from({ length: calls }, time) }));
  }
  for (let i = 0; i < warmUp; i++) time();
  const times = Array.from({ length: repeats }, time);
  return times;
}

function summary(times) {
  const s = [...times].sort((a, b) => a - b);
  return { median_ms: quantile(s, 0.5), p90_ms: quantile(s, 0.9), min_ms: s[0], mean_ms: s.reduce((a, b) => a + b, 0) / s.length };
}

const modules = compiledTree();
const joints = longWalk(22 * 3);

// ---------------------------------------------------------------- Node
// Written out for Node's import, which resolves the modules' relative imports on disk.
const nodeDir = mkdtempSync(join(tmpdir(), 'mlct-bench-cleanup-'));
for (const [path, js] of modules) {
  mkdirSync(dirname(join(nodeDir, path)), { recursive: true });
  writeFileSync(join(nodeDir, path), js);
}
const { cleanupMotion } = await import(pathToFileURL(join(nodeDir, 'cleanup.js')).href);
rmSync(nodeDir, { recursive: true, force: true });
const nodeFirst = measure(cleanupMotion, joints, FRAMES, 'first', 0, 0, CALLS_PER_PAGE);
const nodeWarm = measure(cleanupMotion, joints, FRAMES, 'warm', WARM_UP, repeats, 0);

// ---------------------------------------------------------------- Chromium
const problem = chromiumProblem();
if (problem) throw new Error(problem);
const browser = await launchChromium();
const html = `<!doctype html><meta charset="utf-8"><title>clean-up bench</title>
<script type="module">import * as m from './cleanup.js'; import * as w from './cleanupWarmUp.js';
window.cleanup = m; window.warmUp = w; window.benchReady = true;</script>`;
const headers = { 'Cross-Origin-Opener-Policy': 'same-origin', 'Cross-Origin-Embedder-Policy': 'require-corp' };
async function openPage() {
  const context = await browser.newContext();
  await context.route(`${ORIGIN}/**`, (route) => {
    const url = route.request().url();
    const body = modules.get(new URL(url).pathname.slice(1)) ?? html;
    return route.fulfill({ status: 200, headers, contentType: url.endsWith('.js') ? 'text/javascript' : 'text/html', body });
  });
  const page = await context.newPage();
  await page.goto(`${ORIGIN}/index.html`);
  await page.waitForFunction(() => window.benchReady === true);
  if (!(await page.evaluate(() => window.crossOriginIsolated))) throw new Error('the bench page is not cross-origin isolated: its timer would be coarse');
  return { context, page };
}
const inPage = (page, mode) =>
  page.evaluate(
    ([measureSource, data, frames, mode, warmUp, repeats, calls]) => {
      const measure = new Function(`return (${measureSource})`)();
      const warm = mode === 'warmed' ? (schedule) => window.warmUp.warmUpCleanup(undefined, schedule) : warmUp;
      return measure(window.cleanup.cleanupMotion, Float32Array.from(data), frames, mode, warm, repeats, calls);
    },
    [measure.toString(), Array.from(joints), FRAMES, mode, WARM_UP, repeats, CALLS_PER_PAGE],
  );
let chromiumFirst;
let chromiumWarmed;
let chromiumWarm;
let version;
try {
  version = browser.version();
  chromiumFirst = [];
  chromiumWarmed = [];
  for (let p = 0; p < pages; p++) {
    for (const mode of ['first', 'warmed']) {
      const { context, page } = await openPage();
      (mode === 'first' ? chromiumFirst : chromiumWarmed).push(await inPage(page, mode));
      await context.close();
    }
  }
  const { context, page } = await openPage();
  chromiumWarm = await inPage(page, 'warm');
  await context.close();
} finally {
  await browser.close();
}

const callMedians = (runs) => Array.from({ length: CALLS_PER_PAGE }, (_, k) => median(runs.map((r) => r[k])));
const result = {
  header: benchHeader(`node scripts/bench-cleanup.mjs${process.argv.slice(2).length ? ` ${process.argv.slice(2).join(' ')}` : ''}`),
  what: 'web/src/motion/cleanup.ts cleanupMotion, 196 frames x 22 joints (float32 in, as the worker hands them over)',
  frames: FRAMES,
  chromium: {
    where: 'main thread of a page (as the site runs it), headless, cross-origin isolated',
    engine: `Chromium ${version}`,
    pages,
    first_call_ms: callMedians(chromiumFirst),
    first_call_all_ms: chromiumFirst.map((r) => r[0]),
    after_warm_up: {
      what: 'web/src/motion/cleanupWarmUp.ts warmUpCleanup() first (as the page runs it while the models load), then the calls',
      warm_up_calls: chromiumWarmed[0].warm_up_ms.length,
      warm_up_total_ms: median(chromiumWarmed.map((r) => r.warm_up_ms.reduce((a, b) => a + b, 0))),
      warm_up_longest_call_ms: median(chromiumWarmed.map((r) => Math.max(...r.warm_up_ms))),
      first_call_ms: callMedians(chromiumWarmed.map((r) => r.calls)),
      first_call_all_ms: chromiumWarmed.map((r) => r.calls[0]),
    },
    warm: { warm_up: WARM_UP, repeats, ...summary(chromiumWarm) },
  },
  node: {
    engine: `node ${process.version} (V8 ${process.versions.v8})`,
    first_call_ms: nodeFirst,
    warm: { warm_up: WARM_UP, repeats, ...summary(nodeWarm) },
  },
  cpu: cpus()[0]?.model ?? 'unknown',
  cpu_count: cpus().length,
  load_average_1m: loadavg()[0],
  created: new Date().toISOString(),
};
writeFileSync(out, JSON.stringify(result, null, 2) + '\n');
const f = (ms) => ms.toFixed(2);
console.log(
  `cleanupMotion, 196 frames. Chromium (${pages} fresh pages): calls 1-${CALLS_PER_PAGE} median ${result.chromium.first_call_ms.map(f).join(', ')} ms; `
  + `after the warm-up (${f(result.chromium.after_warm_up.warm_up_total_ms)} ms, longest call ${f(result.chromium.after_warm_up.warm_up_longest_call_ms)} ms) ${result.chromium.after_warm_up.first_call_ms.map(f).join(', ')} ms; `
  + `warm median ${f(result.chromium.warm.median_ms)} ms, p90 ${f(result.chromium.warm.p90_ms)} ms. `
  + `Node: first ${nodeFirst.map(f).join(', ')} ms; warm median ${f(result.node.warm.median_ms)} ms. Load ${result.load_average_1m.toFixed(1)}. Wrote ${out}`,
);
