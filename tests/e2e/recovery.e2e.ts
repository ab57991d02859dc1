/**
 * The built page recovering from faults of its own files, in headless Chromium: a service worker
 * that stored the site before the server sent COOP/COEP, a missing worker script, onnxruntime's
 * JavaScript loader or its .wasm failing. Each fault is named in words, and once it is gone
 * Retry (not a reload) reaches "Models ready" within 10 s.
 */
import type { Browser, Page } from 'playwright-core';
import { afterAll, beforeAll, describe, expect, it } from 'vitest';
import { buildSite, chromiumProblem, launchChromium, modelsProblem, startPreview } from '../../scripts/lib/harness.mjs';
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
      // The service worker registers once the models are ready, and then holds every page file.
      await page.evaluate(async () => void (await navigator.serviceWorker.ready));
      await page.waitForFunction(() => navigator.serviceWorker.controller !== null, null, { timeout: 60_000 });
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

  it('raised no uncaught page errors', () => {
    expect(pageErrors).toEqual([]);
  });
});
