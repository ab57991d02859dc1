/**
 * The built page in headless Chromium, served with COOP/COEP like `npm start`:
 * prompt, sliders, generation, moving skeleton, latency numbers, GLB download,
 * and the page under real conditions: stalled and damaged downloads, hostile input,
 * keyboard only, a screen reader's view (axe-core), a phone, no network.
 */
import { readFileSync, writeFileSync } from 'node:fs';
import { createRequire } from 'node:module';
import { loadavg } from 'node:os';
import { join } from 'node:path';
import type { Browser, BrowserContextOptions, Page } from 'playwright-core';
import { afterAll, beforeAll, describe, expect, it } from 'vitest';
import { buildSite, chromiumProblem, launchChromium, modelsProblem, REPO, startPreview } from '../../scripts/lib/harness.mjs';
import { benchHeader } from '../../scripts/lib/benchHeader.mjs';
import { displayPrompt, isBlankPrompt } from '../../web/src/prompt';
import { startStallProxy } from './proxy';
import { AnimationMixer, LoopOnce, Vector3 } from 'three';
import { BVHLoader } from 'three/examples/jsm/loaders/BVHLoader.js';

const require = createRequire(import.meta.url);

const skipReason = chromiumProblem() ?? modelsProblem();

let browser: Browser;
let server: { url: string; close: () => Promise<void> };
const pageErrors: string[] = [];

const dialogs: string[] = [];
/** On the main page only (the fault tests fail requests on purpose): console errors and failed requests. */
const mainConsoleErrors: string[] = [];
const mainFailedRequests: string[] = [];

async function openPage(path = '', options: BrowserContextOptions = {}, base = server.url, watch?: (page: Page) => void): Promise<Page> {
  // A fresh context per page: empty Cache Storage, so every page really downloads and checks the models.
  const context = await browser.newContext({ viewport: { width: 1280, height: 800 }, acceptDownloads: true, ...options });
  const page = await context.newPage();
  watch?.(page);
  page.on('pageerror', (error) => pageErrors.push(error.message));
  page.on('dialog', (dialog) => {
    dialogs.push(dialog.message());
    void dialog.dismiss();
  });
  await page.goto(new URL(path, base).href);
  return page;
}

async function waitReady(page: Page, timeout = 90_000): Promise<void> {
  await page.waitForFunction(() => /Models ready/.test(document.getElementById('status')?.textContent ?? ''), null, { timeout });
}

/** The caption the controls on screen must produce (main.ts showLabel), computed here from the controls alone. */
async function expectedCaption(page: Page): Promise<string> {
  const c = await page.evaluate(() => {
    const value = (id: string) => (document.getElementById(id) as HTMLInputElement | HTMLTextAreaElement).value;
    return { prompt: value('prompt'), nfe: Number(value('nfe')), omega: Number(value('omega')), seconds: Number(value('seconds')), seed: value('seed') };
  });
  const details = `${c.seconds.toFixed(1)} s, NFE ${c.nfe}, ω ${c.omega.toFixed(1)}, seed ${Number(c.seed)}`;
  return isBlankPrompt(c.prompt) ? `Empty prompt: unconditional motion. ${details}` : `“${displayPrompt(c.prompt)}”: ${details}`;
}

/** Elements that parse HTML into the page would add: none may appear, whatever is typed. */
function activeContentCount(page: Page): Promise<number> {
  return page.evaluate(() => document.querySelectorAll('script, img, iframe, object, embed, [onerror], [onload], [id^="pwn"]').length);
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
    page = await openPage('?threads=2', {}, server.url, (p) => {
      p.on('console', (message) => void (message.type() === 'error' && mainConsoleErrors.push(message.text())));
      p.on('requestfailed', (request) => void mainFailedRequests.push(`${request.url()} (${request.failure()?.errorText})`));
      p.on('response', (response) => void (response.status() >= 400 && mainFailedRequests.push(`${response.url()} (HTTP ${response.status()})`)));
    });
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
    expect(await page.locator('#licence').innerText()).not.toMatch(/\.\./);
    expect(await page.locator('#generate-hint').innerText()).toBe('Ctrl+Enter generates; releasing a slider regenerates.');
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
    // No service worker: once it controls the page (sooner on an idle machine) it fetches the
    // helper's import itself, and page.route() never sees that request.
    const context = await browser.newContext({ serviceWorkers: 'block' });
    const noHelper = await context.newPage();
    noHelper.on('pageerror', (error) => pageErrors.push(error.message));
    // The helper worker's own script is not routable, but its requests are. With ?backend=wasm the
    // inference worker imports ORT's module before it starts the helper (worker.ts startRuntime),
    // so the second request for that module is the helper's: failing it makes its ORT start fail.
    let ortImports = 0;
    // Imports only: a failed import is fetched once more to name its status (runtime/session.ts explainImportFailure).
    await noHelper.route('**/assets/ort.wasm.min*', (route) =>
      route.request().resourceType() !== 'fetch' && ++ortImports === 2 ? route.fulfill({ status: 404, body: 'not found' }) : route.fallback());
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

  it('downloads a cleaned motion as a rotation-only BVH that three.js\'s BVHLoader, as it comes, reads within 1 mm of the shown joints', async () => {
    await waitForMotion(page);
    await page.waitForFunction(() => window.mlct?.shownMotion() != null, null, { timeout: 60_000 });
    const shown = await page.evaluate(() => {
      const m = window.mlct!.shownMotion()!;
      return { joints: [...m.joints], frames: m.frames, fps: m.fps, cleanup: m.cleanup };
    });
    expect(shown.cleanup).toBe(true);
    const [download] = await Promise.all([page.waitForEvent('download'), page.locator('#download-bvh').click()]);
    const text = readFileSync(await download.path(), 'utf8');
    // Position channels on the root only: what a humanoid importer keeps.
    expect(text.match(/CHANNELS 6 /g)).toHaveLength(1);
    const { skeleton, clip } = new BVHLoader().parse(text);
    const names = (JSON.parse(readFileSync(join(REPO, 'public/models/manifest.json'), 'utf8')) as { motion: { joint_names: string[] } }).motion.joint_names;
    const bones = names.map((name) => skeleton.getBoneByName(name)!);
    const root = skeleton.bones[0]!;
    const mixer = new AnimationMixer(root);
    const action = mixer.clipAction(clip);
    action.setLoop(LoopOnce, 1);
    action.clampWhenFinished = true;
    action.play();
    let worst = 0;
    const p = new Vector3();
    for (let f = 0; f < shown.frames; f++) {
      action.time = f / shown.fps;
      mixer.update(0);
      root.updateMatrixWorld(true);
      bones.forEach((bone, j) => {
        bone.getWorldPosition(p);
        const at = (f * names.length + j) * 3;
        worst = Math.max(worst, Math.hypot(p.x - (shown.joints[at] as number), p.y - (shown.joints[at + 1] as number), p.z - (shown.joints[at + 2] as number)));
      });
    }
    expect(worst).toBeLessThan(1e-3);
  });

  it('downloads a GLB that parses as glTF 2.0 with a skin and an animation', async () => {
    const [download] = await Promise.all([page.waitForEvent('download'), page.locator('#download-glb').click()]);
    expect(download.suggestedFilename()).toMatch(/^mlct-a-person-walks-forward-and-waves-seed\d+-nfe4-w\d\.\d-\d\.\ds\.glb$/);
    const glb = readFileSync(await download.path());
    const validator = require('gltf-validator') as { validateBytes(data: Uint8Array): Promise<{ issues: { numErrors: number; numWarnings: number; messages: unknown[] } }> };
    const report = await validator.validateBytes(new Uint8Array(glb));
    expect(report.issues.messages).toEqual([]);
    expect([report.issues.numErrors, report.issues.numWarnings]).toEqual([0, 0]);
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

  it('loads the models from Cache Storage on the next visit, and removes an older export\'s files from it', async () => {
    const modelsUrl = new URL('models/', server.url).href;
    // What an older export and an older cache layout would have left; another folder's entry must stay.
    const stale = [`${modelsUrl}decoder.fp32.onnx?sha256=${'0'.repeat(64)}`, `${modelsUrl}old_denoiser.onnx?sha256=${'1'.repeat(64)}`];
    const elsewhere = new URL(`other/models/decoder.fp32.onnx?sha256=${'2'.repeat(64)}`, server.url).href;
    await page.evaluate(async ([urls, other]) => {
      const cache = await caches.open('mlct-models-v1');
      for (const url of [...urls, other]) await cache.put(url, new Response(new Uint8Array(1_800_000)));
      await (await caches.open('mlct-models-v0')).put(urls[0], new Response('old layout'));
    }, [stale, elsewhere] as const);
    const again = await page.context().newPage();
    await again.goto(new URL('?threads=2', server.url).href);
    await again.waitForFunction(() => window.mlct !== undefined, null, { timeout: 60_000 });
    const load = await again.evaluate(async () => (await window.mlct!.ready).load);
    expect(load.files.map((f) => f.fromCache)).toEqual([true, true, true, true]);
    expect(await again.locator('#status').innerText()).toMatch(/from cache/);
    type Asset = { file: string; sha256: string };
    const manifest = JSON.parse(readFileSync(join(REPO, 'public/models/manifest.json'), 'utf8')) as { models: Record<string, Asset & { web_graph?: Asset }> };
    // Each model file, and the web form of those that have one (runtime/webGraph.ts).
    const assets = Object.values(manifest.models).flatMap((m) => [m, ...(m.web_graph ? [m.web_graph] : [])]);
    const current = assets.map((m) => `${modelsUrl}${m.file}?sha256=${m.sha256}`).sort();
    const storedCount = () => again.evaluate(async () => (await (await caches.open('mlct-models-v1')).keys()).length);
    for (let i = 0; i < 50 && (await storedCount()) !== current.length + 1; i++) await again.waitForTimeout(200);
    const stored = await again.evaluate(async () => ({
      names: (await caches.keys()).filter((name) => name.startsWith('mlct-models-')),
      keys: (await (await caches.open('mlct-models-v1')).keys()).map((r) => r.url).sort(),
    }));
    expect(stored.names).toEqual(['mlct-models-v1']);
    expect(stored.keys).toEqual([...current, elsewhere].sort());
    await again.close();
  });

  it('generates an example with the keyboard alone: the first Tab reaches the prompt, arrows never pick an example', async () => {
    const examples = await page.evaluate(() => window.mlct!.manifest.examples);
    await page.locator('#prompt').fill('a person sits down');
    await page.locator('#prompt').press('Control+Enter');
    await page.waitForFunction(() => window.mlct?.lastResult()?.params.prompt === 'a person sits down', null, { timeout: 60_000 });
    const activeId = () => page.evaluate(() => document.activeElement?.id || document.activeElement?.tagName || '');
    // A click on the heading moves the keyboard's starting point to the top of the page.
    await page.locator('header h1').click();
    await page.keyboard.press('Tab');
    expect(await activeId()).toBe('prompt');
    await page.keyboard.press('Tab');
    expect(await activeId()).toBe('SUMMARY');
    // On the closed control, arrows must not change the prompt or start anything.
    for (const key of ['ArrowDown', 'ArrowDown', 'ArrowUp']) await page.keyboard.press(key);
    expect(await page.locator('#prompt').inputValue()).toBe('a person sits down');
    expect(await page.locator('#examples').evaluate((d: HTMLDetailsElement) => d.open)).toBe(false);
    await page.keyboard.press('Enter');
    expect(await page.locator('#examples').evaluate((d: HTMLDetailsElement) => d.open)).toBe(true);
    await page.keyboard.press('Tab');
    await page.keyboard.press('Tab');
    expect(await page.evaluate(() => document.activeElement?.textContent)).toBe(examples[1]);
    await page.keyboard.press('Enter');
    await page.waitForFunction((text) => window.mlct?.lastResult()?.params.prompt === text, examples[1], { timeout: 60_000 });
    expect(await page.locator('#prompt').inputValue()).toBe(examples[1]);
    expect(await page.locator('#examples').evaluate((d: HTMLDetailsElement) => d.open)).toBe(false);
    expect(await activeId()).toBe('SUMMARY');
    expect(await page.locator('#motion-label').innerText()).toBe(await expectedCaption(page));
  });

  it.each([
    ['empty', ''],
    ['NUL-only', '\u0000\u0000\u0000'],
    ['zero-width-only', '\u200b\u200c\ufeff \u2060'],
  ])('runs an %s prompt as unconditional motion, worded as the Python side words it', async (_name, prompt) => {
    await page.evaluate((text) => {
      (document.getElementById('prompt') as HTMLTextAreaElement).value = text;
      document.getElementById('generate')?.click();
    }, prompt);
    await page.waitForFunction((text) => window.mlct?.lastResult()?.params.prompt === text, prompt, { timeout: 60_000 });
    expect(await page.evaluate(() => window.mlct?.lastResult()?.unconditional)).toBe(true);
    expect(await page.locator('#motion-label').innerText()).toMatch(/^Empty prompt: unconditional motion\. \d+\.\d s, NFE/);
    expect(await page.locator('#motion-label').innerText()).toBe(await expectedCaption(page));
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
    const context = await browser.newContext({ serviceWorkers: 'block' });
    const broken = await context.newPage();
    broken.on('pageerror', (error) => pageErrors.push(error.message));
    // The model file itself (not its web form: that one has its own test below).
    const file = (JSON.parse(readFileSync(join(REPO, 'public/models/manifest.json'), 'utf8')) as { models: Record<string, { file: string }> }).models[model]!.file;
    await broken.route('**/models/*.onnx', async (route) => {
      if (!route.request().url().endsWith(`/${file}`)) return route.fallback();
      if (fault === 'missing') return route.fulfill({ status: 404, body: 'not found' });
      const response = await route.fetch();
      const body = Buffer.from(await response.body());
      if (fault === 'truncated') return route.fulfill({ response, body: body.subarray(0, body.length >> 1) });
      body[body.length >> 1] ^= 0xff;
      return route.fulfill({ response, body });
    });
    await broken.goto(server.url);
    await broken.waitForSelector('[data-notice="load"]', { timeout: 60_000 });
    expect(await broken.locator('[data-notice="load"] p').innerText()).toMatch(expected);
    expect(await broken.locator('[data-notice="load"] button').innerText()).toBe('Retry');
    await broken.locator('#prompt').fill('still typing works');
    await broken.locator('#generate').click();
    await broken.waitForSelector('[data-notice="generate"]');
    expect(await broken.locator('[data-notice="generate"]').innerText()).toMatch(/models failed to load/);
    await context.close();
  });

  it('without COOP/COEP, says why it runs on one thread, also when one thread is the default', async () => {
    // No service worker: it would fetch the page past the route that drops the headers.
    const context = await browser.newContext({ serviceWorkers: 'block' });
    const plain = await context.newPage();
    plain.on('pageerror', (error) => pageErrors.push(error.message));
    await plain.route((url) => url.pathname === '/' || url.pathname.endsWith('/index.html'), async (route) => {
      const response = await route.fetch();
      const headers = { ...response.headers() };
      delete headers['cross-origin-opener-policy'];
      delete headers['cross-origin-embedder-policy'];
      return route.fulfill({ response, headers });
    });
    for (const path of ['', '?threads=2']) {
      await plain.goto(new URL(path, server.url).href);
      await waitReady(plain);
      expect(await plain.evaluate(() => crossOriginIsolated)).toBe(false);
      expect(await plain.locator('#status').innerText()).toMatch(/1 thread\b/);
      expect(await plain.locator('[data-notice^="runtime-"]').innerText()).toMatch(/^Running on one thread.*not cross-origin isolated.*Cross-Origin-Opener-Policy/);
    }
    await waitForMotion(plain);
    await context.close();
  });

  it("names every damaged file of one load together (a truncated decoder and a byte-flipped denoiser's web form), with Retry", async () => {
    const context = await browser.newContext({ serviceWorkers: 'block' });
    const broken = await context.newPage();
    broken.on('pageerror', (error) => pageErrors.push(error.message));
    const models = (JSON.parse(readFileSync(join(REPO, 'public/models/manifest.json'), 'utf8')) as { models: Record<string, { file: string; web_graph?: { file: string } }> }).models;
    const decoderFile = models.decoder!.file;
    // The denoiser's web form where it has one (its row in the load panel is the denoiser's).
    const denoiserFile = models.denoiser!.web_graph?.file ?? models.denoiser!.file;
    await broken.route('**/models/*.onnx', async (route) => {
      const url = route.request().url();
      if (!url.endsWith(`/${decoderFile}`) && !url.endsWith(`/${denoiserFile}`)) return route.fallback();
      const response = await route.fetch();
      const body = Buffer.from(await response.body());
      if (url.endsWith(`/${decoderFile}`)) return route.fulfill({ response, body: body.subarray(0, body.length - 1000) });
      body[body.length >> 1] ^= 0xff;
      return route.fulfill({ response, body });
    });
    await broken.goto(server.url);
    await broken.waitForSelector('[data-notice="load"]', { timeout: 60_000 });
    const notice = broken.locator('[data-notice="load"]');
    expect(await notice.locator('p').innerText()).toBe('2 problems stopped the models from loading; fix them all, then press Retry:');
    const items = (await notice.locator('li').allInnerTexts()).sort();
    expect(items).toHaveLength(2);
    expect(items[0]).toMatch(new RegExp(`^${decoderFile.replaceAll('.', '\\.')}: truncated: \\d+ of \\d+ bytes`));
    expect(items[1]).toMatch(new RegExp(`^${denoiserFile.replaceAll('.', '\\.')}: sha256 [0-9a-f]{64} does not match`));
    expect(await notice.locator('button').innerText()).toBe('Retry');
    expect(await broken.locator('#load-files li[data-stage="failed"]').count()).toBe(2);
    await context.close();
  });

  it.each([
    ['a missing onnxruntime .wasm', '**/ort/ort-wasm-simd-threaded.wasm', 404, /^ort-wasm-simd-threaded\.wasm: not found at http:\/\/\S+\/ort\/ort-wasm-simd-threaded\.wasm \(HTTP 404\): onnxruntime cannot start without it/],
    ['a .wasm the server answers with a 503', '**/ort/ort-wasm-simd-threaded.wasm', 503, /^ort-wasm-simd-threaded\.wasm: HTTP 503 from http:\/\/\S+\/ort\/ort-wasm-simd-threaded\.wasm: onnxruntime cannot start/],
    ['a tokenizer.json without its "decoder" part', '**/models/tokenizer.json', 200, /^tokenizer\.json: is not a tokenizer this page can read \(Tokenizer must contain a "decoder" property\): re-run the export to rewrite it$/],
  ] as const)('names %s and what to do, never only the raw runtime error', async (_name, pattern, status, expected) => {
    const context = await browser.newContext({ serviceWorkers: 'block' });
    const broken = await context.newPage();
    broken.on('pageerror', (error) => pageErrors.push(error.message));
    const tokenizer = JSON.parse(readFileSync(join(REPO, 'public/models/tokenizer.json'), 'utf8')) as Record<string, unknown>;
    delete tokenizer.decoder;
    await broken.route(pattern, (route) =>
      status === 200
        ? route.fulfill({ status, contentType: 'application/json', body: JSON.stringify(tokenizer) })
        : route.fulfill({ status, body: 'no such file' }),
    );
    await broken.goto(new URL('?backend=wasm', server.url).href);
    await broken.waitForSelector('[data-notice="load"]', { timeout: 60_000 });
    expect(await broken.locator('[data-notice="load"] p').innerText()).toMatch(expected);
    await context.close();
  });

  it('retries a stalled download, says so, and after the last try names the file with Retry; Retry resumes the rest', async () => {
    const proxy = await startStallProxy(server.url);
    let starving = true;
    // The text encoder: a third of it at 6 MB/s, then silence, on every try while `starving`.
    const encoderFile = (JSON.parse(readFileSync(join(REPO, 'public/models/manifest.json'), 'utf8')) as { models: { text_encoder: { file: string } } }).models.text_encoder.file;
    proxy.plan = (path) => (starving && path.endsWith(`/${encoderFile}`) ? { share: 1 / 3, bytesPerSecond: 6e6 } : null);
    // 6 s of silence per try: the page plays its first motion meanwhile (the encoder loads after
    // it), and on a loaded 2-core machine typing and clicking must fit inside the last try.
    const stalled = await openPage('?stall=6', {}, proxy.url);
    try {
      const row = stalled.locator('#load-files li[data-file^="text_encoder"]');
      await stalled.waitForFunction(() => /MB\/s\), (about \d+ s|under a second) left\.$/.test(document.getElementById('load-summary')?.textContent ?? ''), null, { timeout: 30_000 });
      await row.locator('.file-state', { hasText: 'try 2 of 3 (no data for 6 s)' }).waitFor({ timeout: 30_000 });
      // The page stays usable meanwhile, and Generate says it waits.
      await stalled.locator('#prompt').fill('a person waits patiently');
      await stalled.locator('#generate').click();
      expect(await stalled.locator('#generate').innerText()).toBe('Waiting for the models…');
      await stalled.waitForSelector('[data-notice="load"]', { timeout: 60_000 });
      expect(await stalled.locator('[data-notice="load"] p').innerText()).toMatch(
        /^text_encoder[^ ]*\.onnx: download failed after 3 tries \(no data for 6 s; [\d.]+ of [\d.]+ MB received\): check the connection, then press Retry$/,
      );
      await stalled.waitForSelector('[data-notice="generate"]');
      expect(await stalled.locator('#status').innerText()).toBe('Models not loaded.');
      const encoderTries = proxy.requests.filter((r) => r.path.endsWith(`/${encoderFile}`));
      console.log('DBG', JSON.stringify(proxy.requests));
      expect(encoderTries, JSON.stringify(encoderTries)).toHaveLength(3);
      expect(encoderTries[0]?.range).toBeUndefined();
      expect(encoderTries[1]?.range).toMatch(/^bytes=\d+-$/); // resumed, not started over
      expect(await stalled.locator('#load-files li[data-stage="ready"]').count()).toBe(3);
      starving = false;
      const before = proxy.requests.length;
      await stalled.locator('[data-notice="load"] button').click();
      await waitReady(stalled);
      await waitForMotion(stalled);
      // Only the stalled file went over the network again: the three sessions built were kept.
      const again = proxy.requests.slice(before).filter((r) => r.path.endsWith('.onnx')).map((r) => r.path.split('/').pop()?.split('.')[0]);
      expect(new Set(again)).toEqual(new Set(['text_encoder']));
      expect(await stalled.locator('[data-notice="load"]').count()).toBe(0);
      expect(await stalled.locator('#load-progress').count()).toBe(0);
    } finally {
      await stalled.context().close();
      await proxy.close();
    }
  });

  it('keeps the page width with a 10,000-character prompt: the caption is clamped with an ellipsis', async () => {
    const long = `a person walks ${'x'.repeat(10_000)}`;
    await page.evaluate((text) => {
      (document.getElementById('prompt') as HTMLTextAreaElement).value = text;
      document.getElementById('generate')?.click();
    }, long);
    await page.waitForFunction((n) => window.mlct?.lastResult()?.params.prompt.length === n, long.length, { timeout: 60_000 });
    const box = await page.evaluate(() => ({
      width: document.documentElement.scrollWidth,
      viewport: window.innerWidth,
      captionHeight: document.getElementById('motion-label')?.getBoundingClientRect().height ?? 0,
    }));
    expect(box.width).toBeLessThanOrEqual(box.viewport);
    expect(box.captionHeight).toBeLessThan(100);
    const caption = await page.locator('#motion-label').innerText();
    expect(caption).toMatch(/^“a person walks x+…”: /);
    expect(caption).toBe(await expectedCaption(page));
  });

  it('refuses invalid seeds ("abc", "-5", "1e20", ...) with a message, keeps what was typed and generates nothing', async () => {
    await page.locator('#seed').fill('7');
    await page.locator('#seed').blur(); // "change"
    await page.waitForFunction(() => window.mlct?.lastResult()?.params.seed === 7, null, { timeout: 60_000 });
    await page.evaluate(() => ((window as unknown as { __before: unknown }).__before = window.mlct?.lastResult()));
    for (const typed of ['abc', '-5', '1e20', '4294967296', '12.5', '0x10', '']) {
      await page.locator('#seed').fill(typed);
      await page.locator('#seed').blur();
      await page.locator('#generate').click();
      await page.waitForSelector('[data-notice="input"]');
      expect(await page.locator('[data-notice="input"]').innerText()).toBe(
        `Seed must be a whole number from 0 to 4294967295; "${typed}" is not. Type one, or press the dice for a random seed.`,
      );
      expect(await page.locator('#seed').inputValue()).toBe(typed);
      expect(await page.locator('#seed').getAttribute('aria-invalid')).toBe('true');
    }
    await page.waitForTimeout(300);
    // The same result object: nothing ran.
    expect(await page.evaluate(() => window.mlct?.lastResult() === (window as unknown as { __before: unknown }).__before)).toBe(true);
    await page.locator('#seed').fill('8');
    await page.locator('#seed').blur();
    await page.waitForFunction(() => window.mlct?.lastResult()?.params.seed === 8, null, { timeout: 60_000 });
    expect(await page.locator('[data-notice="input"]').count()).toBe(0);
    expect(await page.locator('#seed').getAttribute('aria-invalid')).toBe('false');
  });

  it('marks Generate busy while a generation runs, and idle after it', async () => {
    await page.locator('#prompt').fill('a person stretches both arms');
    const during = await page.evaluate(() => {
      const button = document.getElementById('generate') as HTMLButtonElement;
      button.click();
      return { text: button.textContent, busy: button.getAttribute('aria-busy'), stage: document.querySelector('.stage')?.getAttribute('aria-busy') };
    });
    expect(during).toEqual({ text: 'Generating…', busy: 'true', stage: 'true' });
    await page.waitForFunction(() => window.mlct?.lastResult()?.params.prompt === 'a person stretches both arms', null, { timeout: 60_000 });
    await page.waitForFunction(() => document.getElementById('generate')?.getAttribute('aria-busy') === 'false');
    expect(await page.locator('#generate').innerText()).toBe('Generate');
  });

  it('says why a measurement stopped when a slider moves during it, and charts what it measured', async () => {
    await page.locator('#prompt').fill('a person turns around');
    await page.locator('#prompt').press('Control+Enter');
    await page.waitForFunction(() => window.mlct?.lastResult()?.params.prompt === 'a person turns around', null, { timeout: 60_000 });
    await page.locator('#measure').click();
    expect(await page.locator('#measure').innerText()).toBe('Measuring…');
    await page.waitForFunction(() => document.querySelectorAll('#latency-chart circle.point').length >= 1, null, { timeout: 60_000 });
    await page.waitForTimeout(400);
    await page.evaluate(() => {
      const omega = document.getElementById('omega') as HTMLInputElement;
      omega.value = '3';
      omega.dispatchEvent(new Event('input'));
      omega.dispatchEvent(new Event('change'));
    });
    await page.waitForSelector('[data-notice="measure"]', { timeout: 60_000 });
    const text = await page.locator('[data-notice="measure"]').innerText();
    expect(text).toMatch(/^Measurement stopped: a newer request \(a control changed\) stopped it after (\d) of 8 NFE values\. The chart shows the NFE values measured; press Measure to measure all 8\.$/);
    expect(await page.locator('#measure').innerText()).toBe('Measure NFE 1–8');
    await page.waitForFunction(() => window.mlct?.lastResult()?.params.omega === 3, null, { timeout: 60_000 });
  });

  it('survives 52 hostile prompts: no page error, no dialog, nothing injected, the caption always the controls', async () => {
    const hostile = [
      '', ' ', '\t\n\r', '\u0000', '\u0000a person walks\u0000', '\u200b\u200b', '\u200d', '\ufeff', '\u202e a person walks', '\u2066rtl\u2069',
      'a'.repeat(1_000_000), 'walk '.repeat(2_000), '😀'.repeat(500), '👨‍👩‍👧‍👦 walks', '🏳️‍🌈 dances', 'e\u0301'.repeat(300),
      '一个人向前走', '人が歩いてから座る', '사람이 걷는다', 'شخص يمشي إلى الأمام', 'אדם הולך קדימה', 'a person walks שלום and waves',
      'Ꙭ꙰꙰꙰ ṫ̵̢̻̖̿h̸e̶ ̵z̷a̷l̶g̴o̷', '<img src=x id=pwn1 onerror="window.__pwned=1">', '</textarea><script id=pwn2>window.__pwned=2</script>',
      '<svg id=pwn3 onload=window.__pwned=3>', '"><iframe id=pwn4 src="javascript:window.__pwned=4"></iframe>', "'); window.__pwned=5; ('",
      '${window.__pwned=6}', '{{constructor.constructor("window.__pwned=7")()}}', 'javascript:window.__pwned=8', '<b>bold</b> walks',
      '&lt;script&gt;', '%3Cscript%3E', '\\u003cscript\\u003e', '__proto__', 'constructor', 'toString', 'null', 'undefined', 'NaN', '-1',
      '1e309', 'true', '[object Object]', '\uD800', '\uDFFF lone surrogate', '\u0007\u0008\u001b[31m', 'a\r\nperson\r\nwalks',
      'A PERSON WALKS FORWARD!!!', '   a person walks   ', '[CLS] [SEP] [MASK] [PAD] [UNK]',
    ];
    expect(hostile.length).toBeGreaterThanOrEqual(50);
    const errorsBefore = pageErrors.length;
    const activeBefore = await activeContentCount(page);
    for (const [i, typed] of hostile.entries()) {
      // What the box holds: a textarea turns "\r\n" and "\r" into "\n".
      const prompt = await page.evaluate((text) => {
        const box = document.getElementById('prompt') as HTMLTextAreaElement;
        box.value = text;
        document.getElementById('generate')?.click();
        return box.value;
      }, typed);
      await page.waitForFunction((text) => window.mlct?.lastResult()?.params.prompt === text, prompt, { timeout: 60_000 }).catch((error: unknown) => {
        throw new Error(`hostile prompt #${i} ${JSON.stringify(prompt.slice(0, 40))}: ${String(error)}`);
      });
      expect(await page.locator('#motion-label').innerText()).toBe(await expectedCaption(page));
      expect(await page.locator('[data-notice="generate"]').count()).toBe(0);
    }
    expect(await activeContentCount(page)).toBe(activeBefore);
    expect(await page.evaluate(() => (window as unknown as { __pwned?: number }).__pwned)).toBeUndefined();
    expect(await page.evaluate(() => document.documentElement.scrollWidth <= window.innerWidth)).toBe(true);
    expect(pageErrors.slice(errorsBefore)).toEqual([]);
    expect(dialogs).toEqual([]);
  });

  it('survives a storm of 1,000 random slider changes and 50 Generate clicks: the last controls win', async () => {
    await page.locator('#prompt').fill('a person jumps and spins');
    const errorsBefore = pageErrors.length;
    const heapBefore = await page.evaluate(() => (performance as unknown as { memory?: { usedJSHeapSize: number } }).memory?.usedJSHeapSize ?? 0);
    const changes = await page.evaluate(() => {
      let state = 12345;
      const random = () => (state = (Math.imul(state, 1103515245) + 12345) >>> 0) / 2 ** 32;
      const ids = ['nfe', 'omega', 'seconds', 'seed'];
      let count = 0;
      for (let i = 0; i < 1000; i++) {
        const input = document.getElementById(ids[Math.floor(random() * ids.length)] as string) as HTMLInputElement;
        if (input.id === 'seed') input.value = String(Math.floor(random() * 1e6));
        else {
          const min = Number(input.min);
          const max = Number(input.max);
          const step = Number(input.step);
          input.value = String(min + Math.round((random() * (max - min)) / step) * step);
          input.dispatchEvent(new Event('input'));
        }
        input.dispatchEvent(new Event('change'));
        count++;
        if (i % 20 === 0) document.getElementById('generate')?.click();
      }
      return count;
    });
    expect(changes).toBe(1000);
    const final = await page.evaluate(() => {
      const value = (id: string) => Number((document.getElementById(id) as HTMLInputElement).value);
      return { nfe: value('nfe'), omega: value('omega'), seconds: value('seconds'), seed: value('seed') };
    });
    await page.waitForFunction((f) => {
      const p = window.mlct?.lastResult()?.params;
      return p !== undefined && p.nfe === f.nfe && p.omega === f.omega && p.seconds === f.seconds && p.seed === f.seed;
    }, final, { timeout: 120_000 });
    await page.waitForFunction(() => document.getElementById('generate')?.getAttribute('aria-busy') === 'false', null, { timeout: 60_000 });
    expect(await page.evaluate(() => window.mlct?.lastResult()?.params)).toMatchObject(final);
    expect(await page.locator('#motion-label').innerText()).toBe(await expectedCaption(page));
    const heapAfter = await page.evaluate(() => (performance as unknown as { memory?: { usedJSHeapSize: number } }).memory?.usedJSHeapSize ?? 0);
    expect(heapAfter - heapBefore).toBeLessThan(50e6);
    expect(pageErrors.slice(errorsBefore)).toEqual([]);
    expect(dialogs).toEqual([]);
  });

  it('builds a 3-segment timeline with the keyboard and buttons, plays it, exports its GLB, and a reload of its URL gives the same motion', async () => {
    await waitReady(page);
    const add = async (prompt: string) => {
      await page.locator('#prompt').fill(prompt);
      await page.locator('#timeline-add').click();
    };
    await add('a person walks forward');
    await add('a person waves the right hand');
    await add('a person jumps');
    await add('a person sits down');
    expect(await page.locator('#timeline-segments > li').count()).toBe(4);
    await page.getByRole('button', { name: 'Remove segment 4' }).click();
    expect(await page.locator('#timeline-segments > li').count()).toBe(3);
    await page.locator('#segment-2-seconds').fill('1.5');
    await page.locator('#segment-2-seconds').press('Tab');
    await page.locator('#segment-3-seed').fill('5');
    await page.locator('#segment-3-seed').press('Tab');
    // Reorder with the keyboard: the moved row keeps the focus on its button.
    await page.getByRole('button', { name: 'Move up segment 3' }).focus();
    await page.keyboard.press('Enter');
    expect(await page.locator('#segment-2-prompt').inputValue()).toBe('a person jumps');
    expect(await page.evaluate(() => document.activeElement?.getAttribute('aria-label'))).toBe('Move up segment 2');
    const seconds = Number(await page.locator('#seconds').inputValue());
    expect(await page.locator('#timeline-total').innerText()).toBe(`3 segments, ${(2 * seconds + 1.5).toFixed(1)} s of 60 s.`);

    await page.locator('#timeline-generate').click();
    await page.waitForFunction(() => window.mlct?.shownMotion()?.segments === 3, null, { timeout: 90_000 });
    await waitForMotion(page);
    await page.waitForFunction(() => window.mlct?.shownMotion() != null, null, { timeout: 60_000 });
    const shown = await page.evaluate(() => {
      const m = window.mlct!.shownMotion()!;
      return { frames: m.frames, fps: m.fps, cleanup: m.cleanup, joints: Array.from(m.joints) };
    });
    expect(shown.frames).toBe(Math.round((2 * seconds + 1.5) * shown.fps));
    expect(shown.cleanup).toBe(true);
    expect(await page.locator('#latency-table tr[data-stage^="segment-"]').count()).toBe(3);
    for (const stage of ['segment-1', 'segment-3', 'join', 'cleanup', 'timeline-total']) expect(await stageMs(page, stage)).toBeGreaterThan(0);
    const caption = await page.locator('#motion-label').innerText();
    expect(caption).toMatch(/^Timeline of 3 segments, \d+\.\d s: “a person walks forward” \d\.\d s → “a person jumps” \d\.\d s → “a person waves the right hand” 1\.5 s$/);

    // Plays: the canvas changes between frames.
    const canvas = page.locator('#viewer canvas');
    const first = await canvas.screenshot();
    await page.waitForTimeout(400);
    expect(first.equals(await canvas.screenshot())).toBe(false);

    const [download] = await Promise.all([page.waitForEvent('download'), page.locator('#download-glb').click()]);
    expect(download.suggestedFilename()).toMatch(/^mlct-timeline3-a-person-walks-forward-seed\d+-\d+\.\ds\.glb$/);
    const glb = readFileSync(await download.path());
    const gltf = JSON.parse(glb.subarray(20, 20 + glb.readUInt32LE(12)).toString('utf8'));
    const times = gltf.accessors[gltf.animations[0].samplers[0].input];
    expect(times.count).toBe(shown.frames);
    expect(times.max[0]).toBeCloseTo((shown.frames - 1) / shown.fps, 4);

    // The URL holds the whole state: a fresh page opened on it shows the same motion.
    const link = page.url();
    expect(new URL(link).searchParams.get('timeline')).not.toBeNull();
    expect(new URL(link).searchParams.get('show')).toBe('timeline');
    const again = await openPage(link);
    try {
      await waitReady(again);
      await again.waitForFunction(() => window.mlct?.shownMotion()?.segments === 3, null, { timeout: 90_000 });
      const joints = await again.evaluate(() => Array.from(window.mlct!.shownMotion()!.joints));
      expect(joints.length).toBe(shown.joints.length);
      expect(Math.max(...joints.map((v, i) => Math.abs(v - (shown.joints[i] as number))))).toBeLessThan(1e-5);
      expect(await again.locator('#motion-label').innerText()).toBe(caption);
      expect(await again.locator('#segment-2-seed').inputValue()).toBe('5');
      expect(await again.locator('#cleanup').isChecked()).toBe(true);
    } finally {
      await again.context().close();
    }
  });

  it('cleans a 9.8 s motion on the page, timed in the latency panel; turns the clean-up off and on without generating again', async () => {
    await waitReady(page);
    await waitForMotion(page);
    const frames = await page.evaluate(async () => (await window.mlct!.generate({ seconds: 9.8 }))?.frames);
    expect(frames).toBe(196);
    const cleanupMs = await stageMs(page, 'cleanup');
    expect(cleanupMs).toBeGreaterThan(0);
    console.log(`clean-up of 196 frames on the page: ${cleanupMs} ms`);
    const before = await page.evaluate(() => Array.from(window.mlct!.shownMotion()!.joints));
    await page.locator('#cleanup').uncheck();
    const off = await page.evaluate(() => ({ cleanup: window.mlct!.shownMotion()!.cleanup, joints: Array.from(window.mlct!.shownMotion()!.joints) }));
    expect(off.cleanup).toBe(false);
    expect(off.joints.length).toBe(before.length);
    expect(Math.max(...off.joints.map((v, i) => Math.abs(v - (before[i] as number))))).toBeGreaterThan(1e-3);
    expect(await page.locator('#latency-table tr[data-stage="cleanup"] td').innerText()).toBe('off');
    expect(new URL(page.url()).searchParams.get('cleanup')).toBe('0');
    await page.locator('#cleanup').check();
    const on = await page.evaluate(() => Array.from(window.mlct!.shownMotion()!.joints));
    expect(on).toEqual(before);
    expect(new URL(page.url()).searchParams.get('cleanup')).toBeNull();
    expect(await page.evaluate(() => window.mlct!.shownMotion()!.frames)).toBe(196);
    // The second run of the same code: the first includes compiling it.
    console.log(`clean-up of 196 frames on the page, again: ${await stageMs(page, 'cleanup')} ms`);
  });

  it('generates a 6-segment timeline of 55 s at NFE 2 and reports its latency', async () => {
    const segments = ['a person walks forward', 'a person turns around and walks back', 'a person waves the right hand', 'a person jumps forward', 'a person runs forward', 'a person bows']
      .map((prompt, k) => ({ prompt, seconds: k === 5 ? 9.8 : 9.05, seed: k, nfe: 2, omega: 4 }));
    await waitReady(page);
    await waitForMotion(page);
    const frames = await page.evaluate(async (s) => (await window.mlct!.generateTimeline(s))?.frames ?? 0, segments);
    expect(frames).toBe(1101); // 5 x 9.05 s + 9.8 s at 20 fps: each window was generated on top
    const ms = async (stage: string) => stageMs(page, stage);
    const result = {
      what: 'bench/timeline.json segments in headless Chromium, WASM 2 threads (the e2e main page), NFE 2',
      segment_ms: await Promise.all(segments.map((_, k) => ms(`segment-${k + 1}`))),
      segments_ms: await ms('segments'),
      join_ms: await ms('join'),
      cleanup_ms: await ms('cleanup'),
      page_total_ms: await ms('timeline-total'),
      load_average_1m: loadavg()[0],
      created: new Date().toISOString(),
    };
    for (const value of [...result.segment_ms, result.join_ms, result.cleanup_ms]) expect(value).toBeGreaterThan(0);
    expect(result.page_total_ms).toBeGreaterThanOrEqual(result.segments_ms);
    // Written only on request (MLCT_BENCH_TIMELINE=1): a routine run must not rewrite a measured file.
    if (process.env.MLCT_BENCH_TIMELINE === '1') {
      const header = benchHeader('MLCT_BENCH_TIMELINE=1 npm run test:e2e');
      writeFileSync(join(REPO, 'bench/timeline_web.json'), `${JSON.stringify({ header, ...result }, null, 1)}\n`);
    }
  });

  it('says what the model understood: punch first for a boxer, a notice naming the closest known for a far prompt, and the list of what to type', async () => {
    const generated = async (prompt: string) => {
      await page.locator('#prompt').fill(prompt);
      await page.locator('#generate').click();
      await page.waitForFunction((p) => window.mlct?.lastResult()?.params.prompt === p, prompt, { timeout: 60_000 });
      return page.evaluate(() => window.mlct?.lastResult()?.understood ?? null);
    };
    const boxer = await generated('a boxer throws fast jabs');
    expect(boxer?.actions[0]?.label).toBe('punch');
    // The chosen action is marked; the rows are in the order of their similarity (panels.e2e.ts).
    const chosen = page.locator('#understood li[data-chosen="true"]');
    expect(await chosen.locator('label').innerText()).toBe('punch (chosen)');
    expect(await page.locator('#understood meter').count()).toBe(4); // three actions and the style
    const shown = await chosen.locator('meter').evaluate((m: HTMLMeterElement) => m.value);
    expect(shown).toBeCloseTo(boxer?.actions[0]?.similarity ?? -1, 3);
    expect(await page.locator('#understood-far').count()).toBe(0);

    const far = await generated('the stock market fell today');
    expect(far?.known).toBe(false);
    const notice = page.locator('#understood-far');
    await expect.poll(() => notice.isVisible()).toBe(true);
    const text = await notice.innerText();
    const closest = (far?.actions[0]?.label ?? '').replace(/-/g, ' ');
    expect(text).toContain(`far from everything the model knows`);
    expect(text).toContain(`closest known: ${closest}, ${(far?.style.label ?? '').replace(/-/g, ' ')}`);

    expect(await page.locator('#known-list').evaluate((d: HTMLDetailsElement) => d.open)).toBe(false);
    await notice.getByRole('button', { name: 'What can I type?' }).click();
    expect(await page.locator('#known-list').evaluate((d: HTMLDetailsElement) => d.open)).toBe(true);
    const items = page.locator('#known-list li');
    expect(await items.count()).toBe(await page.evaluate(() => window.mlct?.manifest.understanding?.actions.length));
    expect(await page.locator('#known-list li', { hasText: 'raise up both hands' }).innerText()).toMatch(/^raise up both hands: normal, /);
  });

  it('has no axe-core violation of moderate impact or above, and the 3D view has a name', async () => {
    await page.addScriptTag({ path: require.resolve('axe-core/axe.min.js') });
    const violations = await page.evaluate(async () => {
      const axe = (window as unknown as { axe: { run(context: Document): Promise<{ violations: { id: string; impact: string | null; nodes: { target: string[] }[] }[] }> } }).axe;
      const result = await axe.run(document);
      return result.violations.map((v) => ({ id: v.id, impact: v.impact, targets: v.nodes.map((n) => n.target.join(' ')) }));
    });
    expect(violations.filter((v) => ['moderate', 'serious', 'critical'].includes(v.impact ?? ''))).toEqual([]);
    expect(await page.locator('#viewer canvas').getAttribute('role')).toBe('img');
    expect(await page.locator('#viewer canvas').getAttribute('aria-label')).toMatch(/^Skeleton performing the generated motion\. /);
  });

  it('on a 390x844 phone: the prompt shows without scrolling, every target is at least 24 px, no keyboard hint', async () => {
    const phone = await openPage('', { viewport: { width: 390, height: 844 }, isMobile: true, hasTouch: true });
    try {
      await waitReady(phone);
      await waitForMotion(phone);
      const prompt = await phone.locator('#prompt').boundingBox();
      expect(prompt).not.toBeNull();
      expect(prompt!.y).toBeGreaterThanOrEqual(0);
      expect(prompt!.y + prompt!.height).toBeLessThanOrEqual(844);
      await phone.locator('#known-list summary').click(); // "What can I type?" open: its buttons count too
      expect(await phone.evaluate(() => document.documentElement.scrollWidth)).toBeLessThanOrEqual(390);
      const small = await phone.evaluate(() =>
        [...document.querySelectorAll<HTMLElement>('button, input, select, textarea, summary, a[href], [tabindex]')]
          .filter((e) => e.getClientRects().length > 0 && getComputedStyle(e).visibility !== 'hidden')
          .map((e) => ({ what: e.id || e.textContent?.slice(0, 20) || e.tagName, w: e.getBoundingClientRect().width, h: e.getBoundingClientRect().height }))
          .filter((t) => t.w < 24 || t.h < 24),
      );
      expect(small).toEqual([]);
      expect(await phone.locator('.keys-hint').isVisible()).toBe(false);
      expect(await phone.locator('#generate-hint').innerText()).toBe('Releasing a slider regenerates.');
    } finally {
      await phone.context().close();
    }
  });

  it('opens offline after one visit: the service worker serves the page, the models come from Cache Storage', async () => {
    const own = await startPreview();
    const visit = await openPage('', {}, own.url);
    try {
      await waitReady(visit);
      await waitForMotion(visit);
      await visit.evaluate(async () => void (await navigator.serviceWorker.ready));
      await visit.waitForFunction(() => navigator.serviceWorker.controller !== null, null, { timeout: 60_000 });
      // The site's files are stored once the models are ready (web/src/offline.ts).
      expect(await visit.evaluate(() => window.mlct!.offlineStored())).toBe(true);
      await own.close();
      await expect(fetch(own.url)).rejects.toThrow();
      await visit.reload();
      await waitReady(visit);
      await waitForMotion(visit);
      const load = await visit.evaluate(async () => (await window.mlct!.ready).load);
      expect(load.files.map((f) => f.fromCache)).toEqual([true, true, true, true]);
      await visit.locator('#prompt').fill('a person walks offline');
      await visit.locator('#generate').click();
      await visit.waitForFunction(() => window.mlct?.lastResult()?.params.prompt === 'a person walks offline', null, { timeout: 60_000 });
    } finally {
      await visit.context().close();
      await own.close().catch(() => undefined);
    }
  });

  it('raised no uncaught page errors and opened no dialog; the main page logged no error and no request failed (no /favicon.ico)', () => {
    expect(pageErrors).toEqual([]);
    expect(dialogs).toEqual([]);
    expect(mainConsoleErrors).toEqual([]);
    expect(mainFailedRequests).toEqual([]);
  });
});
