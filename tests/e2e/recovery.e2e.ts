/**
 * The built page recovering from faults of its own files, in headless Chromium: a service worker
 * that stored the site before the server sent COOP/COEP, a missing worker script, onnxruntime's
 * JavaScript loader or its .wasm failing. Each fault is named in words, and once it is gone
 * Retry (not a reload) reaches "Models ready" within 10 s.
 */
import { createHash, randomBytes } from 'node:crypto';
import { readFileSync } from 'node:fs';
import { join } from 'node:path';
import type { Browser, Page } from 'playwright-core';
import { afterAll, beforeAll, describe, expect, it } from 'vitest';
import { buildSite, chromiumProblem, launchChromium, modelsProblem, REPO, startPreview } from '../../scripts/lib/harness.mjs';
import { newPage as pageIn, waitReady } from './pages';
import { startStallProxy } from './proxy';

const skipReason = chromiumProblem() ?? modelsProblem();
/** The issue's bound for a Retry once the fault is gone, on a healthy server. */
const RETRY_READY_MS = 10_000;

let browser: Browser;
let server: { url: string; close: () => Promise<void> };
const pageErrors: string[] = [];

const newPage = (context: Parameters<typeof pageIn>[0]) => pageIn(context, pageErrors);
const statusText = (page: Page) => page.locator('#status').innerText();

/** Presses Retry and returns the ms until "Models ready" (failing past the bound). */
async function retryUntilReady(page: Page): Promise<number> {
  const start = Date.now();
  await page.locator('[data-notice="load"] button', { hasText: 'Retry' }).click();
  await waitReady(page, RETRY_READY_MS);
  return Date.now() - start;
}

type Asset = { file: string; bytes: number; sha256: string };
type ManifestJson = { models: Record<string, Asset & { web_graph?: Asset }>; text: { tokenizer: string } };
const manifestJson = (): ManifestJson => JSON.parse(readFileSync(join(REPO, 'public/models/manifest.json'), 'utf8')) as ManifestJson;
const summary = (page: Page) => page.locator('#load-summary').innerText();

describe.skipIf(skipReason !== null)(`recovery in Chromium${skipReason ? ` (skipped: ${skipReason})` : ''}`, () => {
  beforeAll(async () => {
    await buildSite();
    server = await startPreview();
    browser = await launchChromium();
  });

  afterAll(async () => {
    await browser?.close();
    await server?.close();
  });

  it('a service worker installed without COOP/COEP: once the server sends them, the next reload loads isolated', async () => {
    const proxy = await startStallProxy(server.url);
    proxy.dropHeaders = new Set(['cross-origin-opener-policy', 'cross-origin-embedder-policy']);
    const context = await browser.newContext();
    try {
      const page = await newPage(context);
      await page.goto(proxy.url);
      await waitReady(page);
      expect(await page.evaluate(() => crossOriginIsolated)).toBe(false);
      // Once the models are ready the service worker holds every page file, stored without COOP/COEP.
      await page.evaluate(async () => void (await navigator.serviceWorker.ready));
      await page.waitForFunction(() => navigator.serviceWorker.controller !== null, null, { timeout: 60_000 });
      expect(await page.evaluate(() => window.mlct!.offlineStored())).toBe(true);
      proxy.dropHeaders = new Set();
      for (let reload = 0; reload < 2; reload++) {
        await page.reload();
        await waitReady(page);
        expect(await page.evaluate(() => crossOriginIsolated)).toBe(true);
        expect(await page.locator('[data-notice="load"]').count()).toBe(0);
        expect(await statusText(page)).toMatch(/WebAssembly SIMD|WebGPU/);
      }
    } finally {
      await context.close();
      await proxy.close();
    }
  });

  it('a missing worker script (HTTP 404): named with what to do; Retry starts a fresh worker once it is back', async () => {
    const context = await browser.newContext({ serviceWorkers: 'block' });
    try {
      const page = await newPage(context);
      let missing = true;
      await page.route('**/assets/worker-*.js', (route) => (missing ? route.fulfill({ status: 404, body: 'not found' }) : route.fallback()));
      await page.goto(server.url);
      await page.waitForSelector('[data-notice="load"]', { timeout: 60_000 });
      expect(await page.locator('[data-notice="load"] p').innerText()).toMatch(
        /^worker-[\w-]+\.js: not found at http:\/\/\S+\/assets\/worker-[\w-]+\.js \(HTTP 404\): the inference worker's script is missing: deploy web\/dist whole, then press Retry$/,
      );
      expect(await statusText(page)).toBe('Models not loaded.');
      missing = false;
      console.log(`worker script back: Retry to "Models ready" in ${await retryUntilReady(page)} ms`);
      await page.waitForFunction(() => window.mlct?.lastResult() != null, null, { timeout: 60_000 });
      expect(await page.locator('[data-notice="load"]').count()).toBe(0);
    } finally {
      await context.close();
    }
  });

  it.each([
    ["onnxruntime's JavaScript loader answering 404", '**/assets/ort.wasm.min-*.js', 404,
      /^ort\.wasm\.min-[\w-]+\.js: not found at http:\/\/\S+ \(HTTP 404\): onnxruntime's JavaScript loader is missing from the server: deploy web\/dist whole, its assets\/ folder included, then press Retry$/],
    ["onnxruntime's JavaScript loader answering 500", '**/assets/ort.wasm.min-*.js', 500,
      /^ort\.wasm\.min-[\w-]+\.js: HTTP 500 from http:\/\/\S+: the server failed to send onnxruntime's JavaScript loader: fix the server, then press Retry$/],
    ['a missing onnxruntime .wasm', '**/ort/ort-wasm-simd-threaded.wasm', 404,
      /^ort-wasm-simd-threaded\.wasm: not found at http:\/\/\S+ \(HTTP 404\): onnxruntime cannot start without it: deploy web\/dist whole, its ort\/ folder included, then press Retry$/],
    ['an onnxruntime .wasm answering 500', '**/ort/ort-wasm-simd-threaded.wasm', 500,
      /^ort-wasm-simd-threaded\.wasm: HTTP 500 from http:\/\/\S+: onnxruntime cannot start without it: deploy web\/dist whole, its ort\/ folder included, then press Retry$/],
  ] as const)('%s: named with the one action that fixes it; Retry works once the file is back', async (what, pattern, status, expected) => {
    const context = await browser.newContext({ serviceWorkers: 'block' });
    try {
      const page = await newPage(context);
      let failing = true;
      await page.route(pattern, (route) => (failing ? route.fulfill({ status, body: 'no such file' }) : route.fallback()));
      await page.goto(new URL('?backend=wasm', server.url).href);
      await page.waitForSelector('[data-notice="load"]', { timeout: 60_000 });
      expect(await page.locator('[data-notice="load"] p').innerText()).toMatch(expected);
      failing = false;
      console.log(`${what}, back: Retry to "Models ready" in ${await retryUntilReady(page)} ms`);
      expect(await statusText(page)).toMatch(/WebAssembly SIMD/);
      await page.waitForFunction(() => window.mlct?.lastResult() != null, null, { timeout: 60_000 });
    } finally {
      await context.close();
    }
  });

  it('"Models ready in X ms" after a Retry counts from the Retry, not from the first try', async () => {
    const context = await browser.newContext({ serviceWorkers: 'block' });
    try {
      const page = await newPage(context);
      const decoder = manifestJson().models.decoder!.file;
      let missing = true;
      await page.route(`**/models/${decoder}`, (route) => (missing ? route.fulfill({ status: 404, body: 'not found' }) : route.fallback()));
      await page.goto(server.url);
      await page.waitForSelector('[data-notice="load"]', { timeout: 60_000 });
      await page.waitForTimeout(1500); // time a count from the first try would include
      missing = false;
      const elapsed = await retryUntilReady(page);
      const reported = Number(/Models ready in (\d+) ms/.exec(await statusText(page))?.[1]);
      console.log(`missing decoder, back: Retry to "Models ready" in ${elapsed} ms; the page says ${reported} ms`);
      expect(reported).toBeGreaterThan(0);
      expect(reported).toBeLessThanOrEqual(elapsed);
    } finally {
      await context.close();
    }
  });

  it('counts the tokenizer among the files that failed (three bad files: 3 of 6)', async () => {
    const context = await browser.newContext({ serviceWorkers: 'block' });
    try {
      const page = await newPage(context);
      const m = manifestJson();
      const bad = [m.models.decoder!.file, m.models.denoiser!.file, m.text.tokenizer];
      await page.route('**/models/*', (route) => (bad.some((file) => route.request().url().endsWith(`/${file}`)) ? route.fulfill({ status: 404, body: 'not found' }) : route.fallback()));
      await page.goto(server.url);
      await page.waitForSelector('[data-notice="load"]', { timeout: 60_000 });
      expect(await page.locator('[data-notice="load"] li').count()).toBe(3);
      expect(await summary(page)).toBe('Models not loaded: 3 of 6 files failed.');
      expect(await page.locator('#load-files li[data-stage="failed"]').count()).toBe(2);
      expect(await page.locator('#load-files li[data-stage="building"], #load-files li[data-stage="checking"]').count()).toBe(0);
    } finally {
      await context.close();
    }
  });

  it('a model whose bytes match the manifest but that onnxruntime cannot read: its row fails, never stays on "preparing"', async () => {
    const context = await browser.newContext({ serviceWorkers: 'block' });
    try {
      const page = await newPage(context);
      const m = manifestJson();
      const decoder = m.models.decoder!;
      // Garbage in the file the decoder is built from (its web form where it has one), with a manifest that agrees.
      const target = decoder.web_graph ?? decoder;
      const garbage = randomBytes(target.bytes);
      target.sha256 = createHash('sha256').update(garbage).digest('hex');
      await page.route('**/models/manifest.json', (route) => route.fulfill({ status: 200, contentType: 'application/json', body: JSON.stringify(m) }));
      await page.route(`**/models/${target.file}`, (route) => route.fulfill({ status: 200, contentType: 'application/octet-stream', body: garbage }));
      await page.goto(new URL('?backend=wasm', server.url).href);
      await page.waitForSelector('[data-notice="load"]', { timeout: 60_000 });
      expect(await page.locator('[data-notice="load"] p').innerText()).toMatch(new RegExp(`^${decoder.file.replaceAll('.', '\\.')}: onnxruntime could not load the model`));
      const row = page.locator(`#load-files li[data-file="${decoder.file}"]`);
      expect(await row.getAttribute('data-stage')).toBe('failed');
      expect(await page.locator('#load-files li[data-stage="building"]').count()).toBe(0);
      expect(await summary(page)).toBe('Models not loaded: 1 of 6 files failed.');
    } finally {
      await context.close();
    }
  });

  it('a download that stops: the panel says "stalled" and gives no rate or time left while nothing arrives', async () => {
    const proxy = await startStallProxy(server.url);
    const encoder = manifestJson().models.text_encoder!.file;
    // A third of the text encoder, then silence until the page gives up on the try (?stall=20).
    proxy.plan = (path) => (path.endsWith(`/${encoder}`) ? { share: 1 / 3, bytesPerSecond: 4e6 } : null);
    const context = await browser.newContext({ serviceWorkers: 'block' });
    try {
      const page = await newPage(context);
      await page.goto(new URL('?stall=20', proxy.url).href);
      await page.waitForFunction(() => /stalled: nothing arrived for \d+ s\.$/.test(document.getElementById('load-summary')?.textContent ?? ''), null, { timeout: 60_000 });
      const text = await summary(page);
      expect(text).toMatch(/^Loading the models: [\d.]+ MB of [\d.]+ MB \(\d+ %\), stalled: nothing arrived for \d+ s\.$/);
      expect(text).not.toMatch(/left|MB\/s/);
      // It keeps counting while the silence lasts.
      const seconds = Number(/for (\d+) s/.exec(text)?.[1]);
      await page.waitForFunction((s) => Number(/for (\d+) s/.exec(document.getElementById('load-summary')?.textContent ?? '')?.[1]) > s, seconds, { timeout: 10_000 });
    } finally {
      await context.close();
      await proxy.close();
    }
  });

  it('offline before the first visit had its models: a reload shows a page of our own that says what to do', async () => {
    const own = await startPreview();
    const context = await browser.newContext();
    try {
      const page = await newPage(context);
      // The models never arrive on this visit: it is offline before "Models ready".
      await page.route('**/models/*.onnx', () => new Promise<void>(() => undefined));
      await page.goto(own.url);
      await page.waitForFunction(() => navigator.serviceWorker.controller !== null, null, { timeout: 60_000 });
      expect(await statusText(page)).not.toMatch(/Models ready/);
      await own.close();
      await page.reload();
      expect(await page.locator('#offline').innerText()).toMatch(/^You are offline, and this device does not have the demo yet/);
      expect(await page.locator('button', { hasText: 'Reload' }).count()).toBe(1);
    } finally {
      await context.close();
      await own.close().catch(() => undefined);
    }
  });

  it('raised no uncaught page errors', () => {
    expect(pageErrors).toEqual([]);
  });
});
