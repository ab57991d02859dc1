#!/usr/bin/env node
/**
 * `npm run bench:web [-- --repeats 10]`: measures the built site in headless
 * Chromium on this machine and onnxruntime Python on the same models, in one
 * run, and writes bench/web.json + bench/web.md.
 *   - cold start: navigation start -> first motion in the viewer (empty cache), and again from Cache Storage
 *   - per-stage latency at NFE 1, 2, 4, 8 with 1 and 2 WASM threads (worker-side medians, text encoding included)
 *   - page round trip (message -> worker -> viewer.setMotion), playback frame rate
 *   - the same stages from scripts/bench_onnx_python.py (mlct.onnx_pipeline)
 */
import { spawnSync } from 'node:child_process';
import { mkdirSync, readFileSync, writeFileSync } from 'node:fs';
import { cpus, loadavg } from 'node:os';
import { join, resolve } from 'node:path';
import { buildSite, chromiumProblem, launchChromium, modelsProblem, PUBLIC_DIR, REPO, startPreview } from './lib/harness.mjs';

const NFES = [1, 2, 4, 8];
const THREADS = [1, 2];
/** Targets from the product brief (issue 7). */
const TARGETS = { nfe1TotalMs: 40, nfe4TotalMs: 60, coldStartMs: 3000, pythonRatio: 2 };

function option(name, fallback) {
  const i = process.argv.indexOf(`--${name}`);
  return i >= 0 ? process.argv[i + 1] : fallback;
}
const repeats = Number(option('repeats', '10'));
const outDir = resolve(REPO, option('out', 'bench'));
/** Untimed generations per NFE before timing (WASM tier-up), per page. */
const WARM_UP = Number(option('warm-up', '5'));
if (!Number.isInteger(repeats) || repeats < 1) throw new Error(`--repeats must be a positive integer, got ${option('repeats')}`);

const median = (values) => {
  const s = [...values].sort((a, b) => a - b);
  const m = s.length >> 1;
  return s.length % 2 ? s[m] : (s[m - 1] + s[m]) / 2;
};
const sum = (values) => values.reduce((a, b) => a + b, 0);

async function openUntilMotion(context, url) {
  const page = await context.newPage();
  await page.goto(url);
  await page.waitForFunction(() => window.mlct?.firstMotionMs() != null, null, { timeout: 120_000 });
  return page;
}

/** bench.html: the same worker without the scene, so rendering does not share the CPU. */
async function measureInferenceOnly(context, baseUrl, threads) {
  const page = await context.newPage();
  try {
    await page.goto(new URL(`bench.html?threads=${threads}&backend=wasm`, baseUrl).href);
    await page.waitForFunction(() => window.mlctBench !== undefined, null, { timeout: 120_000 });
    return await page.evaluate(async ([nfes, n, warmUp]) => {
      const bench = window.mlctBench;
      if ('error' in bench) throw new Error(bench.error);
      await bench.ready;
      const c = bench.manifest.controls;
      const params = { prompt: bench.manifest.examples[0] ?? '', nfe: 1, omega: c.omega.default, seconds: c.seconds.default, seed: 0 };
      // Untimed passes first: V8 tiers the WASM up from baseline code during the first runs
      // (on a starved CPU that takes dozens of them); the tables report the steady state.
      await bench.sweep(params, nfes, warmUp);
      const points = await bench.sweep(params, nfes, n);
      return Object.fromEntries(points.map((p) => [p.nfe, p.timings]));
    }, [NFES, repeats, WARM_UP]);
  } finally {
    await page.close();
  }
}

async function measureThreads(browser, baseUrl, threads) {
  const context = await browser.newContext({ viewport: { width: 1280, height: 800 } });
  try {
    const url = `${baseUrl}?threads=${threads}&backend=wasm`;
    let page = await openUntilMotion(context, url);
    const cold = await page.evaluate(async () => ({
      firstMotionMs: window.mlct.firstMotionMs(),
      // The first generation after load runs partly in V8's baseline WASM code.
      firstTimings: window.mlct.lastResult()?.timings,
      ...(await window.mlct.ready),
    }));
    await page.close();
    // Same context: Cache Storage now holds the verified models.
    page = await openUntilMotion(context, url);
    const warm = await page.evaluate(async () => ({ firstMotionMs: window.mlct.firstMotionMs(), ...(await window.mlct.ready) }));
    // One untimed pass per NFE first, as on bench.html (WASM tier-up).
    const sweep = await page.evaluate(async ([nfes, n, warmUp]) => {
      await window.mlct.sweep(nfes, warmUp);
      return window.mlct.sweep(nfes, n);
    }, [NFES, repeats, WARM_UP]);
    const roundTrip = await page.evaluate(async ([nfes, n]) => {
      const out = {};
      for (const nfe of nfes) {
        const times = [];
        for (let seed = 0; seed < n; seed++) {
          const t0 = performance.now();
          await window.mlct.generate({ nfe, seed });
          times.push(performance.now() - t0);
        }
        out[nfe] = times;
      }
      return out;
    }, [NFES, repeats]);
    const frameRate = await page.evaluate(() => new Promise((resolve) => {
      let frames = 0;
      const start = performance.now();
      const tick = (now) => {
        frames++;
        if (now - start < 3000) requestAnimationFrame(tick);
        else resolve((frames * 1000) / (now - start));
      };
      requestAnimationFrame(tick);
    }));
    await page.close();
    const inference = await measureInferenceOnly(context, baseUrl, threads);
    return {
      threads,
      runtime: cold.runtime,
      inferenceOnly: inference,
      coldStart: { firstMotionMs: cold.firstMotionMs, firstGenerationTimings: cold.firstTimings, load: cold.load },
      warmStart: { firstMotionMs: warm.firstMotionMs, load: warm.load },
      stages: Object.fromEntries(sweep.map((p) => [p.nfe, p.timings])),
      pageRoundTripMs: Object.fromEntries(Object.entries(roundTrip).map(([nfe, t]) => [nfe, median(t)])),
      playbackFps: frameRate,
    };
  } finally {
    await context.close();
  }
}

function runPython(prompt, seconds) {
  const python = join(REPO, '.venv/bin/python');
  const result = spawnSync(python, [join(REPO, 'scripts/bench_onnx_python.py'), '--models', join(PUBLIC_DIR, 'models'),
    '--threads', ...THREADS.map(String), '--nfe', ...NFES.map(String), '--repeats', String(repeats), '--prompt', prompt, '--seconds', String(seconds)],
  { cwd: REPO, encoding: 'utf8' });
  if (result.status !== 0) return { error: `bench_onnx_python.py failed (exit ${result.status}): ${(result.stderr || String(result.error)).trim().slice(-800)}` };
  return JSON.parse(result.stdout);
}

const fmt = (ms) => (ms == null ? 'n/a' : ms < 10 ? ms.toFixed(2) : ms.toFixed(1));

function markdown(report) {
  const lines = [];
  lines.push('# Web benchmark (`npm run bench:web`)', '');
  lines.push(`${report.date}, git ${report.git}. ${report.machine.cpus} x ${report.machine.cpu}, load average ${report.machine.loadavg.map((l) => l.toFixed(2)).join(' ')} at start.`);
  lines.push(`Chromium ${report.chromium} headless (SwiftShader WebGL, no GPU), onnxruntime-web ${report.browser[0]?.runtime.ortVersion}, backend ${report.browser[0]?.runtime.backend}; onnxruntime Python ${report.python.onnxruntime ?? 'n/a'}.`);
  lines.push(`Prompt "${report.prompt}", ${report.seconds} s of motion, ${report.repeats} timed repeats per point after ${report.warmUp} untimed ones, medians. Models: ${report.models.map((m) => `${m.file} (${m.precision}, ${(m.bytes / 1e6).toFixed(1)} MB)`).join(', ')}.`, '');
  lines.push('## Targets', '', '| target | measured | met |', '| --- | --- | --- |');
  for (const t of report.targets) lines.push(`| ${t.name} | ${t.measured} | ${t.met ? 'yes' : '**no**'} |`);
  lines.push('', '## Start-up (page load to first motion on screen)', '');
  lines.push('| threads | cold (network) ms | warm (Cache Storage) ms | models ready (cold) ms | of which ORT WASM start-up ms | first generation (NFE ' + report.defaultNfe + ') ms |', '| --- | --- | --- | --- | --- | --- |');
  for (const b of report.browser) {
    lines.push(`| ${b.threads} | ${fmt(b.coldStart.firstMotionMs)} | ${fmt(b.warmStart.firstMotionMs)} | ${fmt(b.coldStart.load.totalMs)} | ${fmt(b.coldStart.load.runtimeMs)} | ${fmt(b.coldStart.firstGenerationTimings?.totalMs)} |`);
  }
  const coldLoad = report.browser.at(-1)?.coldStart.load;
  const helper = coldLoad?.helper;
  lines.push('', 'Per file (cold, 2 threads), in the order the models became ready to run: ' + (coldLoad?.files ?? []).map((f) => `${f.file} fetch+sha256 ${fmt(f.fetchMs)} ms (sha256 alone ${fmt(f.hashMs)} ms), built in ${fmt(f.sessionMs)} ms (${f.builtIn ?? 'inference worker'})`).join('; ') + '.'
    + (helper ? ` Helper worker: ORT start-up ${fmt(helper.runtimeMs)} ms${helper.fallback ? `, FELL BACK to the inference worker (${helper.fallback})` : ''}.` : ' No helper worker (every model built in the inference worker).')
    + ' Downloads, hashing and ORT start-up overlap; the helper worker downloads, checks and builds the text encoder in parallel with the inference worker, which builds the others one at a time, each once its file is verified.');
  lines.push('', '## Per-stage latency, ms (worker-side medians; text encoding never cached here)', '');
  lines.push('"browser, worker alone" is bench.html (the same worker, no scene); "browser, demo page" is the demo while it plays the motion, with WebGL rendered on the CPU (SwiftShader) on this machine; the viewer draws on demand and holds its playback frames while a worker request is in flight (web/src/main.ts). Python ran after the browser had closed.', '');
  lines.push('| side | threads | NFE | text enc. | cluster | denoiser steps (sum) | decode | total | page round trip* |', '| --- | --- | --- | --- | --- | --- | --- | --- | --- |');
  for (const b of report.browser) {
    for (const nfe of NFES) {
      const s = b.inferenceOnly[nfe];
      lines.push(`| browser, worker alone | ${b.threads} | ${nfe} | ${fmt(s.encodeMs)} | ${fmt(s.clusterMs)} | ${fmt(sum(s.stepsMs))} (${s.stepsMs.map(fmt).join(', ')}) | ${fmt(s.decodeMs)} | ${fmt(s.totalMs)} | |`);
    }
  }
  for (const b of report.browser) {
    for (const nfe of NFES) {
      const s = b.stages[nfe];
      lines.push(`| browser, demo page | ${b.threads} | ${nfe} | ${fmt(s.encodeMs)} | ${fmt(s.clusterMs)} | ${fmt(sum(s.stepsMs))} (${s.stepsMs.map(fmt).join(', ')}) | ${fmt(s.decodeMs)} | ${fmt(s.totalMs)} | ${fmt(b.pageRoundTripMs[nfe])} |`);
    }
  }
  for (const r of report.python.results ?? []) {
    const s = r.median;
    lines.push(`| python | ${r.threads} | ${r.nfe} | ${fmt(s.encode_ms)} | ${fmt(s.cluster_ms)} | ${fmt(sum(s.steps_ms))} (${s.steps_ms.map(fmt).join(', ')}) | ${fmt(s.decode_ms)} | ${fmt(s.total_ms)} | |`);
  }
  if (report.python.error) lines.push('', `Python side failed: ${report.python.error}`);
  lines.push('', '*Page round trip: `mlct.generate()` on the page, i.e. message to the worker, inference with the prompt\'s text encoding cached (sliders moved, prompt unchanged), joints back, and `viewer.setMotion` (bone solve). The main thread also renders WebGL on the CPU (SwiftShader) here, which slows message handling.', '');
  lines.push('## Playback', '', '| threads | requestAnimationFrame rate while playing (fps) |', '| --- | --- |');
  for (const b of report.browser) lines.push(`| ${b.threads} | ${b.playbackFps.toFixed(1)} |`);
  lines.push('', 'Measured on a 2-core CPU, other work (a training job) possibly running: numbers vary between runs; compare rows of the same run only.', '');
  return lines.join('\n');
}

function targets(report) {
  const out = [];
  const py = (threads, nfe) => report.python.results?.find((r) => r.threads === threads && r.nfe === nfe)?.median.total_ms;
  for (const b of report.browser) {
    const where = `${b.threads} thread${b.threads > 1 ? 's' : ''}`;
    for (const [label, stages] of [['worker alone', b.inferenceOnly], ['demo page', b.stages]]) {
      out.push({ name: `NFE 1 end to end <= ${TARGETS.nfe1TotalMs} ms (${label}, ${where})`, measured: `${fmt(stages[1].totalMs)} ms`, met: stages[1].totalMs <= TARGETS.nfe1TotalMs });
      out.push({ name: `NFE 4 end to end <= ${TARGETS.nfe4TotalMs} ms (${label}, ${where})`, measured: `${fmt(stages[4].totalMs)} ms`, met: stages[4].totalMs <= TARGETS.nfe4TotalMs });
    }
    out.push({ name: `cold start < ${TARGETS.coldStartMs} ms from localhost (${where})`, measured: `${fmt(b.coldStart.firstMotionMs)} ms`, met: b.coldStart.firstMotionMs < TARGETS.coldStartMs });
    for (const nfe of NFES) {
      const p = py(b.threads, nfe);
      if (p === undefined) continue;
      const ratio = b.inferenceOnly[nfe].totalMs / p;
      out.push({ name: `worker alone within ${TARGETS.pythonRatio}x of onnxruntime Python, NFE ${nfe} (${where})`, measured: `${ratio.toFixed(2)}x (${fmt(b.inferenceOnly[nfe].totalMs)} vs ${fmt(p)} ms)`, met: ratio <= TARGETS.pythonRatio });
    }
  }
  return out;
}

async function main() {
  const problem = modelsProblem() ?? chromiumProblem();
  if (problem) {
    console.error(problem);
    process.exit(1);
  }
  const manifest = JSON.parse(readFileSync(join(PUBLIC_DIR, 'models/manifest.json'), 'utf8'));
  const prompt = manifest.examples[0] ?? '';
  const seconds = manifest.controls.seconds.default;
  console.log('building the site...');
  await buildSite();
  const server = await startPreview();
  const browser = await launchChromium();
  const loadAtStart = loadavg();
  const results = [];
  try {
    for (const threads of THREADS) {
      console.log(`browser, ${threads} thread(s)...`);
      results.push(await measureThreads(browser, server.url, threads));
    }
  } finally {
    await browser.close().catch(() => undefined);
    await server.close();
  }
  console.log('onnxruntime Python...');
  const python = runPython(prompt, seconds);
  const git = spawnSync('git', ['rev-parse', '--short', 'HEAD'], { cwd: REPO, encoding: 'utf8' }).stdout.trim() || 'uncommitted';
  const report = {
    date: new Date().toISOString(),
    git,
    machine: { cpu: cpus()[0]?.model ?? 'unknown', cpus: cpus().length, loadavg: loadAtStart },
    chromium: browser.version(),
    prompt,
    seconds,
    repeats,
    warmUp: WARM_UP,
    defaultNfe: manifest.controls.nfe.default,
    models: Object.values(manifest.models).map((m) => ({ file: m.file, bytes: m.bytes, precision: m.precision, sha256: m.sha256 })),
    browser: results,
    python,
  };
  report.targets = targets(report);
  mkdirSync(outDir, { recursive: true });
  writeFileSync(join(outDir, 'web.json'), `${JSON.stringify(report, null, 2)}\n`);
  writeFileSync(join(outDir, 'web.md'), markdown(report));
  console.log(markdown(report));
}

await main();
