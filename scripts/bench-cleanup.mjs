#!/usr/bin/env node
/**
 * `node scripts/bench-cleanup.mjs [--repeats 500]`: the browser clean-up's (web/src/motion/cleanup.ts)
 * time for the longest motion, 196 frames (9.8 s), in Node's V8, the engine of Chromium. The input is
 * the generated walk of tests/vectors/cleanup.json played forwards and backwards to 196 frames.
 * Writes bench/physics_ts.json; `mlct bench-physics` copies it into bench/physics.{json,md}.
 */
import { mkdtempSync, readFileSync, rmSync, writeFileSync } from 'node:fs';
import { cpus, loadavg, tmpdir } from 'node:os';
import { join, resolve } from 'node:path';
import { pathToFileURL } from 'node:url';
import ts from 'typescript';

const REPO = resolve(import.meta.dirname ?? new URL('.', import.meta.url).pathname, '..');
const FRAMES = 196;
const WARM_UP = 50;

function option(name, fallback) {
  const i = process.argv.indexOf(`--${name}`);
  return i >= 0 ? process.argv[i + 1] : fallback;
}
const repeats = Number(option('repeats', '500'));
const out = resolve(REPO, option('out', 'bench/physics_ts.json'));
if (!Number.isInteger(repeats) || repeats < 10) throw new Error(`--repeats must be an integer >= 10, got ${option('repeats')}`);

/** The TS module compiled as it is (no bundling: it imports nothing) and imported from a temp file. */
async function loadCleanup() {
  const source = readFileSync(join(REPO, 'web/src/motion/cleanup.ts'), 'utf8');
  const { outputText } = ts.transpileModule(source, {
    compilerOptions: { target: ts.ScriptTarget.ES2022, module: ts.ModuleKind.ESNext },
  });
  const dir = mkdtempSync(join(tmpdir(), 'cleanup-bench-'));
  const file = join(dir, 'cleanup.mjs');
  writeFileSync(file, outputText);
  try {
    return await import(pathToFileURL(file).href);
  } finally {
    rmSync(dir, { recursive: true, force: true });
  }
}

function longWalk(stride) {
  const vector = JSON.parse(readFileSync(join(REPO, 'tests/vectors/cleanup.json'), 'utf8'));
  const walk = vector.cases.find((c) => c.name === 'walk');
  const joints = new Float32Array(FRAMES * stride);
  for (let t = 0; t < FRAMES; t++) {
    const i = t % walk.frames;
    const source = Math.floor(t / walk.frames) % 2 === 0 ? i : walk.frames - 1 - i;
    joints.set(walk.joints.slice(source * stride, (source + 1) * stride), t * stride);
  }
  return joints;
}

const quantile = (sorted, q) => sorted[Math.min(sorted.length - 1, Math.floor(q * sorted.length))];

const { cleanupMotion, NUM_JOINTS } = await loadCleanup();
const joints = longWalk(NUM_JOINTS * 3);
for (let i = 0; i < WARM_UP; i++) cleanupMotion(joints, FRAMES);
const times = [];
for (let i = 0; i < repeats; i++) {
  const start = performance.now();
  cleanupMotion(joints, FRAMES);
  times.push(performance.now() - start);
}
times.sort((a, b) => a - b);
const result = {
  what: 'web/src/motion/cleanup.ts cleanupMotion, 196 frames x 22 joints',
  frames: FRAMES,
  repeats,
  warm_up: WARM_UP,
  median_ms: quantile(times, 0.5),
  p90_ms: quantile(times, 0.9),
  min_ms: times[0],
  mean_ms: times.reduce((a, b) => a + b, 0) / times.length,
  engine: `node ${process.version} (V8 ${process.versions.v8})`,
  cpu: cpus()[0]?.model ?? 'unknown',
  cpu_count: cpus().length,
  load_average_1m: loadavg()[0],
  created: new Date().toISOString(),
};
writeFileSync(out, JSON.stringify(result, null, 2) + '\n');
console.log(`cleanupMotion, 196 frames: median ${result.median_ms.toFixed(3)} ms, p90 ${result.p90_ms.toFixed(3)} ms; wrote ${out}`);
