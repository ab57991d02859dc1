#!/usr/bin/env node
/**
 * `npm run bench:web [-- --repeats 10]`: measures the built site in headless
 * Chromium on this machine and onnxruntime Python on the same models, in one
 * run, and writes bench/web.json + bench/web.md.
 *   - cold start: navigation start -> first motion's first frame drawn (empty cache), and again from Cache Storage,
 *     with the load's events (worker and page) on the page's clock; one more cold start traced by Chromium,
 *     each thread's busy time until the first motion (scripts/lib/startupTrace.mjs)
 *   - slider to screen: a slider's change -> the new motion's first frame drawn, split by step (ui/screenPath.ts)
 *   - main-thread ms per drawn animation frame while playing (viewer.frameTimes), playback frame rate
 *   - a 6-segment timeline on the demo page (one worker request), text encodings included
 *   - per-stage latency at NFE 1, 2, 4, 8 with 1 and 2 WASM threads (worker-side medians, text encoding included)
 *   - page round trip (mlct.generate -> worker -> viewer), the same stages from scripts/bench_onnx_python.py
 *   - per-operator time of each model, onnxruntime-web WASM (scripts/profile-ops.mjs) beside onnxruntime
 *     Python (scripts/profile_ops.py), one thread
 */
import { spawnSync } from 'node:child_process';
import { existsSync, mkdirSync, readFileSync, writeFileSync } from 'node:fs';
import { benchHeader, headerMarkdown } from './lib/benchHeader.mjs';
import { cpus, loadavg } from 'node:os';
import { join, resolve } from 'node:path';
import { buildSite, chromiumProblem, launchChromium, modelsProblem, PUBLIC_DIR, REPO, startPreview } from './lib/harness.mjs';
import { traceColdStart } from './lib/startupTrace.mjs';

const NFES = [1, 2, 4, 8];
const THREADS = [1, 2];
/** Targets (issue 20, and issue 19's browser timeline). */
const TARGETS = { coldStartMs: 1500, warmStartMs: 1000, sliderMs: 60, sliderNfe: 2, nfe1TotalMs: 25, nfe4TotalMs: 35, pythonRatio: 1.5, frameJsMs: 4, timelineMs: 300 };
/** The e2e test's 6-segment timeline (tests/e2e/page.e2e.ts), 55 s at NFE 2. */
const TIMELINE_PROMPTS = ['a person walks forward', 'a person turns around and walks back', 'a person waves the right hand', 'a person jumps forward', 'a person runs forward', 'a person bows'];
const TIMELINE_REPEATS = 3;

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
const quantile = (values, q) => {
  const s = [...values].sort((a, b) => a - b);
  return s[Math.min(s.length - 1, Math.floor(q * s.length))];
};

/**
 * In the page, once the first motion is drawn: its time, the first generation's timings and path,
 * and the load's events (the worker's, from its clock, and the page's marks) on the page's clock.
 */
async function startReport() {
  const ready = await window.mlct.ready;
  const events = [
    ...(ready.load.events ?? []).map((e) => ({ event: e.event, ms: e.at - performance.timeOrigin })),
    ...performance.getEntriesByType('mark').filter((m) => m.name.startsWith('mlct:')).map((m) => ({ event: `page ${m.name.slice(5)}`, ms: m.startTime })),
  ].sort((a, b) => a.ms - b.ms);
  // The first generation after load runs partly in V8's baseline WASM code.
  return { firstMotionMs: window.mlct.firstMotionMs(), firstTimings: window.mlct.lastResult()?.timings, firstPath: window.mlct.lastPath(), events, ...ready };
}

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
    const cold = await page.evaluate(startReport);
    await page.close();
    // Same context: Cache Storage now holds the verified models.
    page = await openUntilMotion(context, url);
    const warm = await page.evaluate(startReport);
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
    // Slider to screen: the omega slider released (a change event) while the motion plays, text
    // cached, at NFE 2; each run waits for the first frame of the new motion (ui/screenPath.ts).
    const slider = await page.evaluate(async ([n, nfe]) => {
      await window.mlct.generate({ nfe, seed: 0 });
      const omega = document.getElementById('omega');
      const nfeInput = document.getElementById('nfe');
      nfeInput.value = String(nfe);
      const paths = [];
      for (let k = 0; k < n + 3; k++) {
        await new Promise((resolve) => setTimeout(resolve, 300)); // playing in between, as after a drag
        const before = window.mlct.lastPath();
        omega.value = String(k % 2 ? 3.5 : 4);
        omega.dispatchEvent(new Event('change'));
        await new Promise((resolve) => {
          const poll = () => (window.mlct.lastPath() !== before ? resolve() : setTimeout(poll, 2));
          poll();
        });
        if (k >= 3) paths.push(window.mlct.lastPath()); // the first three: untimed warm-up
      }
      return paths;
    }, [repeats, TARGETS.sliderNfe]);
    // Main-thread time of each drawn frame while playing, and the frame rate.
    const playback = await page.evaluate(() => new Promise((resolve) => {
      let frames = 0;
      const start = performance.now();
      const tick = (now) => {
        frames++;
        if (now - start < 3000) requestAnimationFrame(tick);
        else {
          const times = window.mlct.frameTimes();
          resolve({ fps: (frames * 1000) / (now - start), frameMs: times.slice(Math.max(0, times.length - frames)) });
        }
      };
      requestAnimationFrame(tick);
    }));
    // A 6-segment timeline: one untimed, then fresh prompts each time (no cached or precomputed encoding).
    const timeline = await page.evaluate(async ([prompts, n]) => {
      const runs = [];
      for (let r = 0; r <= n; r++) {
        const segments = prompts.map((prompt, k) => ({ prompt: `${prompt}${' again'.repeat(r + 1)}`, seconds: k === prompts.length - 1 ? 9.8 : 9.05, seed: k, nfe: 2, omega: 4 }));
        const t0 = performance.now();
        const shown = await window.mlct.generateTimeline(segments);
        const ms = performance.now() - t0;
        const cell = (stage) => Number.parseFloat(document.querySelector(`#latency-table tr[data-stage="${stage}"] td`)?.textContent ?? 'NaN');
        if (r > 0) {
          runs.push({
            frames: shown?.frames ?? 0,
            callMs: ms,
            pageMs: cell('timeline-total'),
            segmentsMs: prompts.map((_, k) => cell(`segment-${k + 1}`)),
            joinMs: cell('join'),
            cleanupMs: cell('cleanup'),
          });
        }
      }
      return runs;
    }, [TIMELINE_PROMPTS, TIMELINE_REPEATS]);
    await page.close();
    const inference = await measureInferenceOnly(context, baseUrl, threads);
    // Its own fresh context, after the timed ones: tracing costs the page time of its own.
    const coldTrace = await traceColdStart(context.browser(), url);
    return {
      threads,
      coldTrace,
      runtime: cold.runtime,
      inferenceOnly: inference,
      coldStart: { firstMotionMs: cold.firstMotionMs, firstGenerationTimings: cold.firstTimings, firstPath: cold.firstPath, events: cold.events, load: cold.load },
      warmStart: { firstMotionMs: warm.firstMotionMs, events: warm.events, load: warm.load },
      stages: Object.fromEntries(sweep.map((p) => [p.nfe, p.timings])),
      pageRoundTripMs: Object.fromEntries(Object.entries(roundTrip).map(([nfe, t]) => [nfe, median(t)])),
      slider: { nfe: TARGETS.sliderNfe, paths: slider, medianMs: median(slider.map((p) => p.totalMs)), steps: medianPath(slider) },
      frameJs: { medianMs: median(playback.frameMs), p95Ms: quantile(playback.frameMs, 0.95), frames: playback.frameMs.length },
      playbackFps: playback.fps,
      timeline: { runs: timeline, medianPageMs: median(timeline.map((t) => t.pageMs)), medianSegmentsMs: median(timeline.map((t) => sum(t.segmentsMs))) },
    };
  } finally {
    await context.close();
  }
}

/** Where a traced cold start's wall time went, per thread group (scripts/lib/startupTrace.mjs). */
function traceSection(browser) {
  const traced = browser.filter((b) => b.coldTrace);
  if (traced.length === 0) return [];
  const lines = ['', '### Where a cold start\'s time goes (one more cold start, traced by Chromium)', '',
    'Busy ms of each group of threads from navigation to the first motion drawn (the union of its tasks, per thread, summed over the group\'s threads), and V8\'s WebAssembly compilation within them. These are wall times of threads running or waiting for a core: where they add up to more than cores x window, the threads competed for the CPU. Tracing slows the page a little, so its first motion is not the table\'s.', '',
    `| threads | window (first motion drawn) ms | ${traced[0].coldTrace.threads.map((t) => t.group).join(' | ')} | ${traced[0].coldTrace.wasm.map((w) => `WASM ${w.what}`).join(' | ')} |`,
    `| --- | --- | ${traced[0].coldTrace.threads.map(() => '---').join(' | ')} | ${traced[0].coldTrace.wasm.map(() => '---').join(' | ')} |`];
  for (const b of traced) {
    const t = b.coldTrace;
    const busy = traced[0].coldTrace.threads.map((g) => fmt(t.threads.find((x) => x.group === g.group)?.busyMs ?? 0));
    lines.push(`| ${b.threads} | ${fmt(t.windowMs)} | ${busy.join(' | ')} | ${t.wasm.map((w) => fmt(w.ms)).join(' | ')} |`);
  }
  return lines;
}

/** Step-wise medians of slider-to-screen paths (each step's own median; they need not add up). */
function medianPath(paths) {
  const pick = (f) => median(paths.map(f).filter((v) => v !== undefined));
  return {
    workerMs: pick((p) => p.workerMs),
    messagingMs: pick((p) => p.messagingMs),
    cleanupMs: pick((p) => p.steps.cleanup),
    viewerMs: pick((p) => p.steps.viewer),
    pageMs: pick((p) => p.steps.page),
    frameWaitMs: pick((p) => p.frameWaitMs),
    frameMs: pick((p) => p.frameMs),
  };
}

/** Per-operator profiles: onnxruntime-web's WASM kernels in Node, onnxruntime Python; one thread each. */
function runProfiles() {
  const web = spawnSync(process.execPath, [join(REPO, 'scripts/profile-ops.mjs'), '--runs', '20', '--warm-up', '60'], { cwd: REPO, encoding: 'utf8', maxBuffer: 1 << 28 });
  const py = spawnSync(join(REPO, '.venv/bin/python'), [join(REPO, 'scripts/profile_ops.py'), '--runs', '20', '--warm-up', '60'], { cwd: REPO, encoding: 'utf8' });
  const parse = (r, what) => (r.status === 0 ? JSON.parse(r.stdout) : { error: `${what} failed (exit ${r.status}): ${(r.stderr || String(r.error)).trim().slice(-600)}` });
  return { web: parse(web, 'profile-ops.mjs'), python: parse(py, 'profile_ops.py') };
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
  const best = bestOf(report);
  lines.push('# Web benchmark (`npm run bench:web`)', '');
  lines.push(`${report.date}, git ${report.git}. ${report.machine.cpus} x ${report.machine.cpu}, load average ${report.machine.loadavg.map((l) => l.toFixed(2)).join(' ')} at start, ${report.machine.loadavgEnd.map((l) => l.toFixed(2)).join(' ')} at the end (other work shares these 2 cores: compare rows of one run, not runs).`);
  lines.push(`Chromium ${report.chromium} headless (SwiftShader WebGL, no GPU), onnxruntime-web ${report.browser[0]?.runtime.ortVersion}, backend ${report.browser[0]?.runtime.backend}; onnxruntime Python ${report.python.onnxruntime ?? 'n/a'}.`);
  lines.push(`Prompt "${report.prompt}", ${report.seconds} s of motion, ${report.repeats} timed repeats per point after ${report.warmUp} untimed ones, medians. Models: ${report.models.map((m) => `${m.file} (${m.precision}, ${(m.bytes / 1e6).toFixed(1)} MB)`).join(', ')}.`, '');
  lines.push('## Targets', '', '| target | measured | met |', '| --- | --- | --- |');
  for (const t of report.targets) lines.push(`| ${t.name} | ${t.measured} | ${t.met ? 'yes' : '**no**'} |`);
  lines.push('', '## How to read these numbers', '',
    '- **Cold start**: a fresh browser context (empty HTTP cache and Cache Storage), `performance.now()` at the end of the first animation frame that draws the first motion, i.e. ms since navigation start. **Warm start**: the same context again, models from Cache Storage. The first motion is the default prompt, whose embedding the manifest carries (`text_embeddings`), so it needs the cluster, denoiser and decoder only; the text encoder, its tokenizer and the session helper load after it.',
    '- **Slider to screen**: the omega slider released (a `change` event) while the motion plays, NFE 2, the prompt\'s encoding cached: from the event to the end of the animation frame that first draws the new motion (web/src/ui/screenPath.ts; performance marks `mlct:*`). "worker" is the worker\'s own total; "messaging" the rest of the request-to-answer time (posting, queue, delivery); then the page\'s steps; "frame wait" is the wait for the display\'s next frame; "frame" that frame\'s own main-thread time. Step medians need not add up to the total\'s median.',
    '- **JS per frame**: main-thread ms of each drawn animation frame while the motion plays (the viewer\'s whole `animate()` step: playback, bone posing, three.js draw calls, listeners), `viewer.frameTimes()`. Rasterisation runs in the GPU process (SwiftShader here) and is not in it; the frame rate is.',
    '- **Timeline**: the e2e test\'s 6 segments (55 s, NFE 2) on the demo page, each run with new prompts so no encoding is cached or precomputed; "page" is the latency panel\'s total: the request to the joined, cleaned motion handed to the viewer.',
    '- **Worker alone** (bench.html, no scene) and the Python baseline time the whole pipeline with the text encoder run every time (the sweep never uses the precomputed table).',
    '- **Per operator**: onnxruntime\'s own profiler, one thread, the same inputs: the WASM build (the browser\'s kernels) in Node, and onnxruntime Python (native, AVX-512 here). The profiler adds its own cost per kernel, so its totals exceed the wall medians beside them.', '');
  lines.push('## Start-up (navigation to the first motion drawn)', '');
  lines.push('| threads | cold ms | warm ms | ORT WASM start-up (cold) ms | cluster + denoiser + decoder ready (cold) ms | first generation (cold) ms | all four models ready (cold) ms |', '| --- | --- | --- | --- | --- | --- | --- |');
  const eventAt = (events, name) => events?.find((e) => e.event === name)?.ms;
  for (const b of report.browser) {
    lines.push(`| ${b.threads} | ${fmt(b.coldStart.firstMotionMs)} | ${fmt(b.warmStart.firstMotionMs)} | ${fmt(b.coldStart.load.runtimeMs)} | ${fmt(eventAt(b.coldStart.events, 'core models ready'))} | ${fmt(b.coldStart.firstGenerationTimings?.totalMs)} | ${fmt(eventAt(b.coldStart.events, 'runtime start') + b.coldStart.load.totalMs)} |`);
  }
  for (const [kind, b] of [['cold', best.cold], ['warm', best.warm]]) {
    const events = (kind === 'cold' ? b.coldStart : b.warmStart).events ?? [];
    lines.push('', `Events of the ${kind} start at ${b.threads} thread${b.threads > 1 ? 's' : ''}, ms since navigation (worker events and page marks): ` + events.map((e) => `${e.event} ${fmt(e.ms)}`).join('; ') + '.');
  }
  lines.push(...traceSection(report.browser));
  lines.push('', '## Slider to screen (NFE 2, text cached, motion playing), ms', '');
  lines.push('| threads | total | worker | messaging | clean-up | viewer.setMotion | page updates | frame wait | frame | runs |', '| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |');
  for (const b of report.browser) {
    const s = b.slider.steps;
    lines.push(`| ${b.threads} | ${fmt(b.slider.medianMs)} | ${fmt(s.workerMs)} | ${fmt(s.messagingMs)} | ${fmt(s.cleanupMs)} | ${fmt(s.viewerMs)} | ${fmt(s.pageMs)} | ${fmt(s.frameWaitMs)} | ${fmt(s.frameMs)} | ${b.slider.paths.length} |`);
  }
  lines.push('', '## Playback', '', '| threads | JS per drawn frame, median ms | p95 ms | frames | requestAnimationFrame rate (fps) |', '| --- | --- | --- | --- | --- |');
  for (const b of report.browser) lines.push(`| ${b.threads} | ${fmt(b.frameJs.medianMs)} | ${fmt(b.frameJs.p95Ms)} | ${b.frameJs.frames} | ${b.playbackFps.toFixed(1)} |`);
  lines.push('', `## Timeline: 6 segments, 55 s, NFE 2, on the demo page (${TIMELINE_REPEATS} runs after an untimed one, medians)`, '');
  lines.push('| threads | page total ms | segments in the worker ms (each) | join ms | clean-up ms |', '| --- | --- | --- | --- | --- |');
  for (const b of report.browser) {
    const runs = b.timeline.runs;
    const each = TIMELINE_PROMPTS.map((_, k) => fmt(median(runs.map((r) => r.segmentsMs[k]))));
    lines.push(`| ${b.threads} | ${fmt(b.timeline.medianPageMs)} | ${fmt(b.timeline.medianSegmentsMs)} (${each.join(', ')}) | ${fmt(median(runs.map((r) => r.joinMs)))} | ${fmt(median(runs.map((r) => r.cleanupMs)))} |`);
  }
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
  lines.push('', '*Page round trip: `mlct.generate()` on the page with a new seed, the prompt\'s encoding cached: message to the worker, inference, joints back, clean-up, `viewer.setMotion` and the page updates, until the call returns (not until the frame is drawn: that is the slider-to-screen table).', '');
  lines.push(...profileSection(report.profiles));
  const ideas = join(REPO, 'bench/web_ideas.md');
  if (existsSync(ideas)) lines.push('', readFileSync(ideas, 'utf8').trim(), '');
  return lines.join('\n');
}

/** The operators that take the most time in either runtime, per model, WASM beside native. */
function profileSection(profiles) {
  const lines = ['## Per operator, one thread (onnxruntime profiler, ms per run)', ''];
  if (profiles.web.error || profiles.python.error) return [...lines, `Profiling failed: ${profiles.web.error ?? ''} ${profiles.python.error ?? ''}`];
  lines.push(`${profiles.web.runtime} (Node ${profiles.web.node}) beside ${profiles.python.runtime}; ${profiles.web.runs} profiled runs after ${profiles.web.warmUp} untimed ones; decoder at ${profiles.web.frames} frames.`, '');
  lines.push('| model | wall median WASM / native ms | operator | calls | WASM ms | native ms | WASM / native |', '| --- | --- | --- | --- | --- | --- | --- |');
  for (const [model, web] of Object.entries(profiles.web.models)) {
    const native = profiles.python.models[model];
    const ops = Object.keys({ ...web.ops, ...native.ops }).sort((a, b) => (web.ops[b]?.ms ?? 0) - (web.ops[a]?.ms ?? 0)).slice(0, 6);
    ops.forEach((op, i) => {
      const w = web.ops[op]?.ms;
      const n = native.ops[op]?.ms;
      const head = i === 0 ? `| ${model} | ${fmt(web.medianMs)} / ${fmt(native.medianMs)} ` : '| | ';
      lines.push(`${head}| ${op} | ${Math.round(web.ops[op]?.calls ?? native.ops[op]?.calls ?? 0)} | ${fmt(w)} | ${fmt(n)} | ${w && n ? (w / n).toFixed(1) : 'n/a'} |`);
    });
    const other = Object.entries(web.ops).filter(([op]) => !ops.includes(op)).reduce((a, [, v]) => a + v.ms, 0);
    const otherNative = Object.entries(native.ops).filter(([op]) => !ops.includes(op)).reduce((a, [, v]) => a + v.ms, 0);
    lines.push(`| | | all others | | ${fmt(other)} | ${fmt(otherNative)} | ${otherNative ? (other / otherNative).toFixed(1) : 'n/a'} |`);
  }
  return lines;
}

/** The better thread count for each start-up kind (lower first-motion time). */
function bestOf(report) {
  const by = (f) => report.browser.reduce((a, b) => (f(b) < f(a) ? b : a));
  return { cold: by((b) => b.coldStart.firstMotionMs), warm: by((b) => b.warmStart.firstMotionMs) };
}

function targets(report) {
  const out = [];
  const py = (threads, nfe) => report.python.results?.find((r) => r.threads === threads && r.nfe === nfe)?.median.total_ms;
  const where = (b) => `${b.threads} thread${b.threads > 1 ? 's' : ''}`;
  const better = (f) => report.browser.reduce((a, b) => (f(b) < f(a) ? b : a));
  const { cold, warm } = bestOf(report);
  out.push({ name: `cold start <= ${TARGETS.coldStartMs} ms, first motion drawn (better of 1 and 2 threads)`, measured: `${fmt(cold.coldStart.firstMotionMs)} ms (${where(cold)})`, met: cold.coldStart.firstMotionMs <= TARGETS.coldStartMs });
  out.push({ name: `warm start <= ${TARGETS.warmStartMs} ms from Cache Storage (better)`, measured: `${fmt(warm.warmStart.firstMotionMs)} ms (${where(warm)})`, met: warm.warmStart.firstMotionMs <= TARGETS.warmStartMs });
  const slider = better((b) => b.slider.medianMs);
  out.push({ name: `slider to screen <= ${TARGETS.sliderMs} ms at NFE ${TARGETS.sliderNfe}, text cached (median, better)`, measured: `${fmt(slider.slider.medianMs)} ms (${where(slider)}; other: ${report.browser.filter((b) => b !== slider).map((b) => fmt(b.slider.medianMs)).join(', ')} ms)`, met: slider.slider.medianMs <= TARGETS.sliderMs });
  for (const [nfe, limit] of [[1, TARGETS.nfe1TotalMs], [4, TARGETS.nfe4TotalMs]]) {
    const b = better((x) => x.inferenceOnly[nfe].totalMs);
    out.push({ name: `worker alone NFE ${nfe} <= ${limit} ms, text encoder included (better thread count)`, measured: `${fmt(b.inferenceOnly[nfe].totalMs)} ms (${where(b)}; other: ${report.browser.filter((x) => x !== b).map((x) => fmt(x.inferenceOnly[nfe].totalMs)).join(', ')} ms)`, met: b.inferenceOnly[nfe].totalMs <= limit });
  }
  for (const b of report.browser) {
    for (const nfe of [1, 4]) {
      const p = py(b.threads, nfe);
      if (p === undefined) continue;
      const ratio = b.inferenceOnly[nfe].totalMs / p;
      out.push({ name: `browser / onnxruntime Python <= ${TARGETS.pythonRatio}, NFE ${nfe} (${where(b)} each; per-op table below)`, measured: `${ratio.toFixed(2)}x (${fmt(b.inferenceOnly[nfe].totalMs)} vs ${fmt(p)} ms)`, met: ratio <= TARGETS.pythonRatio });
    }
  }
  for (const b of report.browser) {
    out.push({ name: `JS per drawn frame <= ${TARGETS.frameJsMs} ms (median while playing, ${where(b)})`, measured: `${fmt(b.frameJs.medianMs)} ms (p95 ${fmt(b.frameJs.p95Ms)})`, met: b.frameJs.medianMs <= TARGETS.frameJsMs });
  }
  const tl = report.browser.find((b) => b.threads === 2) ?? report.browser.at(-1);
  out.push({ name: `6-segment timeline <= ${TARGETS.timelineMs} ms on the page, NFE 2, text encodings included (${where(tl)})`, measured: `${fmt(tl.timeline.medianPageMs)} ms (segments in the worker ${fmt(tl.timeline.medianSegmentsMs)} ms)`, met: tl.timeline.medianPageMs <= TARGETS.timelineMs });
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
  if (process.argv.includes('--markdown-only')) {
    // Rewrites web.md from web.json (e.g. after editing bench/web_ideas.md), measuring nothing.
    const stored = JSON.parse(readFileSync(join(outDir, 'web.json'), 'utf8'));
    writeFileSync(join(outDir, 'web.md'), `${headerMarkdown(stored.header)}\n\n${markdown(stored)}`);
    return;
  }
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
  console.log('per-operator profiles...');
  const profiles = runProfiles();
  const git = spawnSync('git', ['rev-parse', '--short', 'HEAD'], { cwd: REPO, encoding: 'utf8' }).stdout.trim() || 'uncommitted';
  const report = {
    header: benchHeader('npm run bench:web'),
    date: new Date().toISOString(),
    git,
    machine: { cpu: cpus()[0]?.model ?? 'unknown', cpus: cpus().length, loadavg: loadAtStart, loadavgEnd: loadavg() },
    chromium: browser.version(),
    prompt,
    seconds,
    repeats,
    warmUp: WARM_UP,
    defaultNfe: manifest.controls.nfe.default,
    models: Object.values(manifest.models).map((m) => ({ file: m.file, bytes: m.bytes, precision: m.precision, sha256: m.sha256 })),
    browser: results,
    python,
    profiles,
  };
  report.targets = targets(report);
  mkdirSync(outDir, { recursive: true });
  writeFileSync(join(outDir, 'web.json'), `${JSON.stringify(report, null, 2)}\n`);
  writeFileSync(join(outDir, 'web.md'), `${headerMarkdown(report.header)}\n\n${markdown(report)}`);
  console.log(markdown(report));
}

await main();
