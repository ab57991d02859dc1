/**
 * The built page in headless Chromium, served with COOP/COEP like `npm start`:
 * prompt, sliders, generation, moving skeleton, latency numbers, GLB download,
 * and the fault paths (bad input, broken model file, no cross-origin isolation).
 */
import { readFileSync } from 'node:fs';
import { join } from 'node:path';
import type { Browser, Page } from 'playwright-core';
import { afterAll, beforeAll, describe, expect, it } from 'vitest';
import { buildSite, chromiumProblem, launchChromium, modelsProblem, REPO, startPreview } from '../../scripts/lib/harness.mjs';

const skipReason = chromiumProblem() ?? modelsProblem();

let browser: Browser;
let server: { url: string; close: () => Promise<void> };
const pageErrors: string[] = [];

async function openPage(path = ''): Promise<Page> {
  // A fresh context per page: empty Cache Storage, so every page really downloads and checks the models.
  const context = await browser.newContext({ viewport: { width: 1280, height: 800 }, acceptDownloads: true });
  const page = await context.newPage();
  page.on('pageerror', (error) => pageErrors.push(error.message));
  await page.goto(new URL(path, server.url).href);
  return page;
}

async function waitForMotion(page: Page, previous = 0): Promise<void> {
  await page.waitForFunction((n) => (window.mlct?.lastResult() ? 1 : 0) > 0 && document.querySelectorAll('#latency-table tr').length > n, previous, { timeout: 60_000 });
}

/** Drags a range input's thumb from `from` to `to` with the mouse, ending in a real release. */
async function dragSlider(page: Page, selector: string, from: number, to: number): Promise<void> {
  const box = await page.locator(selector).boundingBox();
  const range = await page.locator(selector).evaluate((el: HTMLInputElement) => ({ min: Number(el.min), max: Number(el.max) }));
  if (!box) throw new Error(`${selector} is not visible`);
  const thumb = 8; // half of Chromium's default thumb width: the track ends there
  const x = (v: number) => box.x + thumb + ((v - range.min) / (range.max - range.min)) * (box.width - 2 * thumb);
  const y = box.y + box.height / 2;
  await page.mouse.move(x(from), y);
  await page.mouse.down();
  for (let i = 1; i <= 5; i++) await page.mouse.move(x(from + ((to - from) * i) / 5), y);
  await page.mouse.up();
}

function stageMs(page: Page, stage: string): Promise<number> {
  return page.locator(`#latency-table tr[data-stage="${stage}"] td`).innerText().then((t) => Number.parseFloat(t));
}

describe.skipIf(skipReason !== null)(`web page in Chromium${skipReason ? ` (skipped: ${skipReason})` : ''}`, () => {
  let page: Page;

  beforeAll(async () => {
    await buildSite();
    server = await startPreview();
    browser = await launchChromium();
    // Two threads explicitly: the default on a 2-core machine is one (web/src/settings.ts).
    page = await openPage('?threads=2');
  });

  afterAll(async () => {
    await browser?.close();
    await server?.close();
  });

  it('loads cross-origin isolated with multi-threaded WASM', async () => {
    await page.waitForFunction(() => /Models ready/.test(document.getElementById('status')?.textContent ?? ''), null, { timeout: 60_000 });
    expect(await page.evaluate(() => crossOriginIsolated)).toBe(true);
    expect(await page.locator('#status').innerText()).toMatch(/WebAssembly SIMD, 2 threads|WebGPU/);
    expect(await page.locator('#licence').innerText()).toMatch(/CC BY-NC 4\.0/);
    await waitForMotion(page);
  });

  it('builds the text encoder in the session helper worker only when a core is left beside ORT threads', async () => {
    const { load, cores } = await page.evaluate(async () => ({ load: (await window.mlct!.ready).load, cores: navigator.hardwareConcurrency }));
    const where = Object.fromEntries(load.files.map((f) => [f.file.split('.')[0], f.builtIn]));
    if (2 < cores) {
      // This page asks for 2 threads (worker.ts wantHelper).
      expect(load.helper?.fallback).toBeNull();
      expect(load.helper?.runtimeMs).toBeGreaterThan(0);
      expect(where).toEqual({ text_encoder: 'session helper', cluster: 'inference worker', denoiser: 'inference worker', decoder: 'inference worker' });
    } else {
      expect(load.helper).toBeNull();
      expect(Object.values(where)).toEqual(['inference worker', 'inference worker', 'inference worker', 'inference worker']);
    }
  });

  it('with one thread on a multi-core machine, builds the text encoder in the session helper worker', async () => {
    const context = await browser.newContext();
    const one = await context.newPage();
    one.on('pageerror', (error) => pageErrors.push(error.message));
    await one.goto(new URL('?threads=1', server.url).href);
    await waitForMotion(one);
    const load = await one.evaluate(async () => (await window.mlct!.ready).load);
    expect(load.helper?.fallback).toBeNull();
    expect(load.helper?.runtimeMs).toBeGreaterThan(0);
    const where = Object.fromEntries(load.files.map((f) => [f.file.split('.')[0], f.builtIn]));
    expect(where).toEqual({ text_encoder: 'session helper', cluster: 'inference worker', denoiser: 'inference worker', decoder: 'inference worker' });
    await context.close();
  });

  it('falls back to building every session in the inference worker when the helper cannot start', async () => {
    const context = await browser.newContext();
    const noHelper = await context.newPage();
    noHelper.on('pageerror', (error) => pageErrors.push(error.message));
    // The helper worker's own script is not routable, but its requests are. With ?backend=wasm the
    // inference worker imports ORT's module before it starts the helper (worker.ts startRuntime),
    // so the second request for that module is the helper's: failing it makes its ORT start fail.
    let ortImports = 0;
    await noHelper.route('**/assets/ort.wasm.min*', (route) => (++ortImports === 2 ? route.fulfill({ status: 404, body: 'not found' }) : route.fallback()));
    await noHelper.goto(new URL('?backend=wasm&threads=1', server.url).href);
    await waitForMotion(noHelper);
    const load = await noHelper.evaluate(async () => (await window.mlct!.ready).load);
    expect(ortImports).toBe(2);
    expect(load.helper?.fallback).toMatch(/session helper/);
    expect(load.files.map((f) => f.builtIn)).toEqual(['inference worker', 'inference worker', 'inference worker', 'inference worker']);
    await context.close();
  });

  it('generates from a typed prompt after dragging NFE 1 -> 4 and omega, with latency per stage', async () => {
    await page.locator('#prompt').fill('a person walks forward and waves');
    await dragSlider(page, '#nfe', 1, 1);
    await dragSlider(page, '#nfe', 1, 4);
    expect(await page.locator('#nfe').inputValue()).toBe('4');
    await dragSlider(page, '#omega', 4, 6);
    const omega = Number(await page.locator('#omega').inputValue());
    expect(omega).toBeGreaterThan(4);
    await page.locator('#generate').click();
    await page.waitForFunction(() => document.querySelector('#latency-table tr[data-stage="step-4"]') !== null
      && window.mlct?.lastResult()?.params.prompt === 'a person walks forward and waves' && window.mlct.lastResult()?.params.nfe === 4, null, { timeout: 60_000 });
    expect(await page.locator('#latency-table tr[data-stage^="step-"]').count()).toBe(4);
    for (const stage of ['step-1', 'step-4', 'decode', 'total']) expect(await stageMs(page, stage)).toBeGreaterThan(0);
    expect(await page.locator('#motion-label').innerText()).toContain(`NFE 4, ω ${omega.toFixed(1)}`);
    expect(await page.locator('#latency-chart circle.point[data-nfe="4"]').count()).toBe(1);
  });

  it('moves the skeleton: the canvas differs between frames', async () => {
    const canvas = page.locator('#viewer canvas');
    const first = await canvas.screenshot();
    await page.waitForTimeout(400);
    const second = await canvas.screenshot();
    expect(first.equals(second)).toBe(false);
    await page.locator('#strobe').check();
    await page.locator('#follow').check();
    // The README's screenshot, only on request (MLCT_SCREENSHOT=1 npm run test:e2e): its latency
    // table shows this machine's load at the time, so a routine test run must not rewrite it.
    if (process.env.MLCT_SCREENSHOT === '1') await page.screenshot({ path: join(REPO, 'docs/screenshot.png') });
    await page.locator('#strobe').uncheck();
  });

  it('downloads a GLB that parses as glTF 2.0 with a skin and an animation', async () => {
    const [download] = await Promise.all([page.waitForEvent('download'), page.locator('#download-glb').click()]);
    expect(download.suggestedFilename()).toMatch(/^mlct-a-person-walks-forward-and-waves-seed\d+\.glb$/);
    const glb = readFileSync(await download.path());
    expect(glb.readUInt32LE(0)).toBe(0x46546c67); // "glTF"
    expect(glb.readUInt32LE(4)).toBe(2);
    expect(glb.readUInt32LE(8)).toBe(glb.length);
    const jsonLength = glb.readUInt32LE(12);
    expect(glb.readUInt32LE(16)).toBe(0x4e4f534a); // "JSON"
    const gltf = JSON.parse(glb.subarray(20, 20 + jsonLength).toString('utf8'));
    expect(gltf.asset.version).toBe('2.0');
    expect(gltf.skins).toHaveLength(1);
    expect(gltf.skins[0].joints).toHaveLength(22);
    expect(gltf.animations).toHaveLength(1);
    expect(gltf.animations[0].channels.length).toBeGreaterThanOrEqual(22);
  });

  it('measures latency at every NFE for the current prompt on request', async () => {
    const points = await page.locator('#latency-chart circle.point').count();
    await page.locator('#measure').click();
    await page.waitForFunction(() => document.querySelectorAll('#latency-chart circle.point').length === 8, null, { timeout: 120_000 });
    expect(points).toBeLessThan(8);
    const ms = await page.locator('#latency-chart circle.point').evaluateAll((dots) => dots.map((d) => Number(d.getAttribute('data-ms'))));
    expect(ms.every((v) => v > 0)).toBe(true);
  });

  it('loads the models from Cache Storage on the next visit', async () => {
    const again = await page.context().newPage();
    await again.goto(new URL('?threads=2', server.url).href);
    await again.waitForFunction(() => window.mlct !== undefined, null, { timeout: 60_000 });
    const load = await again.evaluate(async () => (await window.mlct!.ready).load);
    expect(load.files.map((f) => f.fromCache)).toEqual([true, true, true, true]);
    expect(await again.locator('#status').innerText()).toMatch(/from cache/);
    await again.close();
  });

  it('generates an example prompt picked from the manifest list', async () => {
    const example = await page.locator('#examples option').nth(2).getAttribute('value');
    expect(example).toBeTruthy();
    await page.locator('#examples').selectOption(example!);
    await page.waitForFunction((text) => window.mlct?.lastResult()?.params.prompt === text, example, { timeout: 60_000 });
    expect(await page.locator('#prompt').inputValue()).toBe(example);
  });

  it('labels an empty prompt as unconditional motion', async () => {
    await page.locator('#prompt').fill('');
    await page.locator('#prompt').press('Control+Enter');
    await page.waitForFunction(() => window.mlct?.lastResult()?.unconditional === true, null, { timeout: 60_000 });
    expect(await page.locator('#motion-label').innerText()).toMatch(/^Unconditional motion/);
  });

  it('truncates an over-long prompt with a notice, and never renders the prompt as HTML', async () => {
    const injected = '<img src=x id=injected onerror="window.__pwned=1"> dances';
    await page.locator('#prompt').fill(`${injected} ${'and spins '.repeat(100)}`);
    await page.locator('#prompt').press('Control+Enter');
    await page.waitForSelector('[data-notice="truncated"]', { timeout: 60_000 });
    expect(await page.locator('[data-notice="truncated"]').innerText()).toMatch(/truncated to \d+ tokens/);
    expect(await page.locator('#motion-label').innerText()).toContain('<img src=x');
    expect(await page.locator('#injected').count()).toBe(0);
    expect(await page.evaluate(() => (window as unknown as { __pwned?: number }).__pwned)).toBeUndefined();
  });

  it('shows only the newest result after a burst of slider changes', async () => {
    await page.locator('#prompt').fill('a person jumps');
    await page.evaluate(() => {
      const seed = document.getElementById('seed') as HTMLInputElement;
      for (let s = 100; s <= 110; s++) {
        seed.value = String(s);
        seed.dispatchEvent(new Event('change'));
      }
    });
    await page.waitForFunction(() => window.mlct?.lastResult()?.params.seed === 110, null, { timeout: 60_000 });
    await page.waitForTimeout(300);
    expect(await page.evaluate(() => window.mlct?.lastResult()?.params.seed)).toBe(110);
    expect(await page.locator('#motion-label').innerText()).toContain('seed 110');
  });

  it.each([
    ['tampered', 'denoiser', /denoiser[^ ]*\.onnx: sha256 [0-9a-f]{64} does not match/],
    ['truncated', 'text_encoder', /text_encoder[^ ]*\.onnx: truncated: \d+ of \d+ bytes/],
    ['missing', 'decoder', /decoder[^ ]*\.onnx: not found at .*\(HTTP 404\)/],
  ] as const)('names a %s model file (%s) and keeps the page usable', async (fault, model, expected) => {
    const context = await browser.newContext();
    const broken = await context.newPage();
    broken.on('pageerror', (error) => pageErrors.push(error.message));
    await broken.route('**/models/*.onnx', async (route) => {
      if (!route.request().url().includes(model)) return route.fallback();
      if (fault === 'missing') return route.fulfill({ status: 404, body: 'not found' });
      const response = await route.fetch();
      const body = Buffer.from(await response.body());
      if (fault === 'truncated') return route.fulfill({ response, body: body.subarray(0, body.length >> 1) });
      body[body.length >> 1] ^= 0xff;
      return route.fulfill({ response, body });
    });
    await broken.goto(server.url);
    await broken.waitForSelector('[data-notice="load"]', { timeout: 60_000 });
    expect(await broken.locator('[data-notice="load"]').innerText()).toMatch(expected);
    await broken.locator('#prompt').fill('still typing works');
    await broken.locator('#generate').click();
    await broken.waitForSelector('[data-notice="generate"]');
    expect(await broken.locator('[data-notice="generate"]').innerText()).toMatch(/models failed to load/);
    await context.close();
  });

  it('falls back to one thread with a notice when the page is not cross-origin isolated', async () => {
    const context = await browser.newContext();
    const plain = await context.newPage();
    await plain.route((url) => url.pathname === '/' || url.pathname.endsWith('/index.html'), async (route) => {
      const response = await route.fetch();
      const headers = { ...response.headers() };
      delete headers['cross-origin-opener-policy'];
      delete headers['cross-origin-embedder-policy'];
      return route.fulfill({ response, headers });
    });
    await plain.goto(new URL('?threads=2', server.url).href);
    await plain.waitForFunction(() => /Models ready/.test(document.getElementById('status')?.textContent ?? ''), null, { timeout: 60_000 });
    expect(await plain.evaluate(() => crossOriginIsolated)).toBe(false);
    expect(await plain.locator('#status').innerText()).toMatch(/1 thread\b/);
    expect(await plain.locator('#notices').innerText()).toMatch(/Running on one thread/);
    await waitForMotion(plain);
    await context.close();
  });

  it('raised no uncaught page errors', () => {
    expect(pageErrors).toEqual([]);
  });
});
