#!/usr/bin/env node
/**
 * Per-operator time of the shipped models in onnxruntime-web's WASM build (the browser's
 * kernels, run here in Node's V8 on one thread), from onnxruntime's own profiler, so that
 * bench/web.md can set it beside onnxruntime in Python (scripts/profile_ops.py) op by op.
 *
 *   node scripts/profile-ops.mjs [--runs 20] [--warm-up 60]   -> JSON on stdout
 *
 * Inputs are the benchmark's: the first example prompt's tokens, a 4 s (80-frame) decode.
 * Each model is profiled in a child process, because onnxruntime-web prints the profile to
 * stdout. Runs before profiling starts let V8 tier the WASM up (its baseline code is slower).
 */
import { spawnSync } from 'node:child_process';
import { closeSync, mkdtempSync, openSync, readFileSync, rmSync } from 'node:fs';
import { tmpdir } from 'node:os';
import { join } from 'node:path';
import { fileURLToPath } from 'node:url';

const REPO = join(fileURLToPath(import.meta.url), '../..');
const MODELS = process.env.MLCT_MODELS_DIR ?? join(REPO, 'public/models');
const option = (name, fallback) => {
  const i = process.argv.indexOf(`--${name}`);
  return i >= 0 ? process.argv[i + 1] : fallback;
};
const RUNS = Number(option('runs', '20'));
const WARM_UP = Number(option('warm-up', '60'));
const FRAMES = Number(option('frames', '80'));

async function child(key) {
  const ort = await import('onnxruntime-web/wasm');
  const { Tokenizer } = await import('@huggingface/tokenizers');
  ort.env.wasm.numThreads = 1;
  ort.env.logLevel = 'error';
  const manifest = JSON.parse(readFileSync(join(MODELS, 'manifest.json'), 'utf8'));
  const spec = manifest.models[key];
  // As the worker builds them (web/src/runtime/modelSession.ts): a model with a web form from it,
  // its weights rebuilt by webGraph.ts (no imports of its own: transformed and loaded as it is).
  let bytes = readFileSync(join(MODELS, spec.file));
  let options = { executionProviders: ['wasm'], graphOptimizationLevel: spec.precision === 'fp32' ? 'disabled' : 'all', freeDimensionOverrides: { batch: 1 } };
  if (spec.web_graph) {
    const { transformWithOxc } = await import('vite');
    const { code } = await transformWithOxc(readFileSync(join(REPO, 'web/src/runtime/webGraph.ts'), 'utf8'), 'webGraph.ts', { lang: 'ts' });
    const { externalWeights } = await import(`data:text/javascript,${encodeURIComponent(code)}`);
    const externalData = [{ path: spec.web_graph.weights, data: externalWeights(new Uint8Array(bytes), spec.web_graph) }];
    options = { executionProviders: ['wasm'], graphOptimizationLevel: 'disabled', freeDimensionOverrides: { ...spec.web_graph.fixed_dimensions }, externalData };
    bytes = readFileSync(join(MODELS, spec.web_graph.file));
  }
  const plain = await ort.InferenceSession.create(bytes, options);
  const T = (type, data, dims) => new ort.Tensor(type, data, dims);
  const { tokens, dim } = manifest.latent;
  const readJson = (file) => JSON.parse(readFileSync(join(MODELS, file), 'utf8'));
  const ids = new Tokenizer(readJson(manifest.text.tokenizer), readJson(manifest.text.tokenizer_config)).encode(manifest.examples[0]).ids;
  const noise = (n) => Float32Array.from({ length: n }, (_, i) => Math.sin(i * 12.9898) * 0.5);
  const feeds = {
    text_encoder: () => ({ input_ids: T('int64', BigInt64Array.from(ids, BigInt), [1, ids.length]), attention_mask: T('int64', new BigInt64Array(ids.length).fill(1n), [1, ids.length]) }),
    cluster: () => ({ embedding: T('float32', noise(manifest.text.embedding_dim), [1, manifest.text.embedding_dim]) }),
    denoiser: () => ({
      sample: T('float32', noise(tokens * dim), [1, tokens, dim]),
      timestep: T('float32', Float32Array.of(0.5), [1]),
      embedding: T('float32', noise(manifest.text.embedding_dim), [1, manifest.text.embedding_dim]),
      omega: T('float32', Float32Array.of(4), [1]),
      reference: T('float32', noise(tokens * dim), [1, tokens, dim]),
    }),
    decoder: () => ({ latent: T('float32', noise(tokens * dim), [1, tokens, dim]), length: T('int64', BigInt64Array.of(BigInt(FRAMES)), [1]) }),
  }[key]();
  for (let i = 0; i < WARM_UP; i++) await plain.run(feeds);
  const wall = [];
  for (let i = 0; i < RUNS; i++) {
    const t0 = performance.now();
    await plain.run(feeds);
    wall.push(performance.now() - t0);
  }
  await plain.release();
  // A second object of the same model with the profiler on, warmed the same way (the profile is its own runs).
  const profiled = await ort.InferenceSession.create(bytes, { ...options, enableProfiling: true });
  for (let i = 0; i < WARM_UP; i++) await profiled.run(feeds);
  profiled.startProfiling?.();
  for (let i = 0; i < RUNS; i++) await profiled.run(feeds);
  process.stdout.write(`\nWALL ${JSON.stringify(wall)}\n`);
  profiled.endProfiling();
}

/** Sums the profiler's kernel times by operator over the last `runs` model runs; ms per run. */
export function aggregate(events, runs) {
  const runEvents = events.filter((e) => e.name === 'model_run');
  const lastRuns = runEvents.slice(-runs);
  const from = lastRuns[0]?.ts ?? 0;
  const byOp = {};
  for (const e of events) {
    if (e.cat !== 'Node' || !e.name.endsWith('_kernel_time') || e.ts < from) continue;
    const op = e.args?.op_name ?? 'unknown';
    const entry = (byOp[op] ??= { ms: 0, calls: 0 });
    entry.ms += e.dur / 1000 / lastRuns.length;
    entry.calls += 1 / lastRuns.length;
  }
  const runMs = lastRuns.reduce((sum, e) => sum + e.dur / 1000, 0) / Math.max(1, lastRuns.length);
  return { runMs, ops: byOp };
}

function parseChild(stdout) {
  const wallLine = stdout.split('\n').find((l) => l.startsWith('WALL '));
  const start = stdout.indexOf('\n[', stdout.indexOf('WALL ')) + 1;
  const events = JSON.parse(stdout.slice(start, stdout.lastIndexOf(']') + 1));
  const wall = JSON.parse(wallLine.slice(5)).sort((a, b) => a - b);
  return { events, medianMs: wall[wall.length >> 1] };
}

async function main() {
  const key = option('child', null);
  if (key) return child(key);
  const out = { runtime: 'onnxruntime-web (WASM SIMD, 1 thread) in Node', node: process.version, runs: RUNS, warmUp: WARM_UP, frames: FRAMES, models: {} };
  for (const model of ['text_encoder', 'cluster', 'denoiser', 'decoder']) {
    // The child's stdout goes to a file: onnxruntime-web writes its profile (megabytes) with
    // synchronous writes, which a full pipe answers with EAGAIN.
    const work = mkdtempSync(join(tmpdir(), 'mlct-profile-'));
    const outFile = join(work, 'stdout.txt');
    const fd = openSync(outFile, 'w');
    let stdout;
    try {
      const result = spawnSync(process.execPath, [fileURLToPath(import.meta.url), '--child', model, '--runs', String(RUNS), '--warm-up', String(WARM_UP), '--frames', String(FRAMES)], { cwd: REPO, encoding: 'utf8', stdio: ['ignore', fd, 'pipe'] });
      if (result.status !== 0) throw new Error(`profiling ${model} failed: ${(result.stderr ?? String(result.error)).slice(-800)}`);
      stdout = readFileSync(outFile, 'utf8');
    } finally {
      closeSync(fd);
      rmSync(work, { recursive: true, force: true });
    }
    const { events, medianMs } = parseChild(stdout);
    out.models[model] = { medianMs, ...aggregate(events, RUNS) };
  }
  process.stdout.write(`${JSON.stringify(out, null, 1)}\n`);
}

await main();
