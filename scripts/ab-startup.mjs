#!/usr/bin/env node
/**
 * Interleaved A/B of two built sites' start-up, for ideas whose effect is smaller than this
 * machine's run-to-run spread (bench/web_ideas.md):
 *   node scripts/ab-startup.mjs <dist A> <dist B> [--pairs 6] [--threads 2]
 * Each pair opens A and B in fresh browser contexts (alternating which goes first), a cold start
 * and then a warm one from the same context, and prints each row and the medians: first motion
 * drawn, ORT ready, the cluster + denoiser + decoder builds, and the first generation (all ms since
 * navigation). Build the two folders with `npx vite build` (copy web/dist away between builds).
 */
import { existsSync } from 'node:fs';
import { loadavg } from 'node:os';
import { join, resolve } from 'node:path';
import { chromiumProblem, launchChromium, REPO } from './lib/harness.mjs';

const args = process.argv.slice(2);
const option = (name, fallback) => {
  const at = args.indexOf(`--${name}`);
  return at >= 0 ? Number(args[at + 1]) : fallback;
};
const dists = args.filter((a, i) => !a.startsWith('--') && !args[i - 1]?.startsWith('--')).map((d) => resolve(d));
const PAIRS = option('pairs', 6);
const THREADS = option('threads', 2);
if (dists.length !== 2 || dists.some((d) => !existsSync(join(d, 'index.html')))) {
  console.error('usage: node scripts/ab-startup.mjs <dist A> <dist B> [--pairs 6] [--threads 2] (each a built site: index.html inside)');
  process.exit(2);
}
const problem = chromiumProblem();
if (problem) {
  console.error(problem);
  process.exit(1);
}

const { preview } = await import('vite');
const serve = async (outDir) => {
  const server = await preview({ configFile: join(REPO, 'vite.config.ts'), logLevel: 'warn', build: { outDir }, preview: { port: 0, strictPort: false, host: '127.0.0.1' } });
  return { url: server.resolvedUrls.local[0], close: () => server.close() };
};

/** The page's own load events (worker and page marks), ms since navigation. */
async function startUp() {
  const ready = await window.mlct.ready;
  const at = Object.fromEntries((ready.load.events ?? []).map((e) => [e.event, e.at - performance.timeOrigin]));
  const first = window.mlct.firstMotionMs();
  const built = (file) => at[`${file} ready`] - at[`${file} building`];
  return { first, ortReady: at['runtime ready'], builds: at['core models ready'] - at['runtime ready'], denoiser: built('denoiser.int8.onnx'), decoder: built('decoder.fp32.onnx'), generation: first - at['core models ready'] };
}

const servers = { A: await serve(dists[0]), B: await serve(dists[1]) };
const browser = await launchChromium();
const rows = [];
try {
  for (let i = 0; i < PAIRS; i++) {
    for (const arm of i % 2 ? ['B', 'A'] : ['A', 'B']) {
      const context = await browser.newContext({ viewport: { width: 1280, height: 800 } });
      const row = { arm, load: Number(loadavg()[0].toFixed(2)) };
      for (const kind of ['cold', 'warm']) {
        const page = await context.newPage();
        await page.goto(`${servers[arm].url}?threads=${THREADS}&backend=wasm`);
        await page.waitForFunction(() => window.mlct?.firstMotionMs() != null, null, { timeout: 120_000 });
        row[kind] = await page.evaluate(startUp);
        await page.close();
      }
      rows.push(row);
      console.log(JSON.stringify(row, (k, v) => (typeof v === 'number' ? Math.round(v * 10) / 10 : v)));
      await context.close();
    }
  }
} finally {
  await browser.close();
  for (const s of Object.values(servers)) await s.close();
}
const median = (xs) => {
  const s = [...xs].sort((a, b) => a - b);
  return s.length % 2 ? s[(s.length - 1) / 2] : (s[s.length / 2 - 1] + s[s.length / 2]) / 2;
};
console.log(`\nmedians, ${THREADS} thread(s), ${PAIRS} pairs; A = ${dists[0]}, B = ${dists[1]}`);
for (const arm of ['A', 'B']) {
  for (const kind of ['cold', 'warm']) {
    const r = rows.filter((x) => x.arm === arm).map((x) => x[kind]);
    const cell = (key) => median(r.map((x) => x[key])).toFixed(0);
    console.log(`${arm} ${kind}: first motion ${cell('first')}, ORT ready ${cell('ortReady')}, builds ${cell('builds')} (denoiser ${cell('denoiser')}, decoder ${cell('decoder')}), first generation ${cell('generation')}`);
  }
}
