/**
 * The page's panels in headless Chromium: the figure first on a phone and kept in view by
 * Generate, the desktop layout as it was, the timeline's 60 s limit (Add and links), "Understood
 * as" in the order of the numbers it shows, the time scrubber's step, Follow for locomotion, and
 * the quality each NFE and ω buys beside the latency chart.
 */
import { readFileSync } from 'node:fs';
import { join } from 'node:path';
import type { Browser, Page } from 'playwright-core';
import { afterAll, beforeAll, describe, expect, it } from 'vitest';
import { buildSite, chromiumProblem, launchChromium, modelsProblem, REPO, startPreview } from '../../scripts/lib/harness.mjs';
import type { QualityEntry } from '../../web/src/quality';
import { newPage, waitForShown, waitReady } from './pages';

const skipReason = chromiumProblem() ?? modelsProblem();

let browser: Browser;
let server: { url: string; close: () => Promise<void> };
const pageErrors: string[] = [];

/** Sets a control's value as typing would, without the "change" that regenerates. */
async function setValue(page: Page, id: string, value: string): Promise<void> {
  await page.evaluate(([target, text]) => {
    const input = document.getElementById(target as string) as HTMLInputElement;
    input.value = text as string;
    input.dispatchEvent(new Event('input'));
  }, [id, value]);
}

/** Generates from the prompt box with these controls, by the Generate button; resolves once shown. */
async function generate(page: Page, prompt: string, seconds: number, seed: number): Promise<void> {
  await page.locator('#prompt').fill(prompt);
  await setValue(page, 'seconds', String(seconds));
  await setValue(page, 'seed', String(seed));
  await page.locator('#generate').click();
  await waitForShown(page, { prompt, seed });
}

/** How far the shown motion's root (joint 0) gets from its start, horizontally, metres. */
function rootTravel(page: Page): Promise<number> {
  return page.evaluate(() => {
    const m = window.mlct!.shownMotion()!;
    const stride = m.joints.length / m.frames;
    let farthest = 0;
    for (let f = 1; f < m.frames; f++) {
      farthest = Math.max(farthest, Math.hypot((m.joints[f * stride] as number) - (m.joints[0] as number), (m.joints[f * stride + 2] as number) - (m.joints[2] as number)));
    }
    return farthest;
  });
}

describe.skipIf(skipReason !== null)(`panels in Chromium${skipReason ? ` (skipped: ${skipReason})` : ''}`, () => {
  let page: Page;

  beforeAll(async () => {
    await buildSite();
    server = await startPreview();
    browser = await launchChromium();
    page = await newPage(await browser.newContext({ viewport: { width: 1280, height: 800 } }), pageErrors);
    await page.goto(server.url);
    await waitReady(page);
    await page.waitForFunction(() => window.mlct?.shownMotion() != null, null, { timeout: 90_000 });
  });

  afterAll(async () => {
    await browser?.close();
    await server?.close();
  });

  it('the latency panel shows the quality the manifest stores per NFE and ω: a table row each and a chart point per NFE', async () => {
    const quality = (JSON.parse(readFileSync(join(REPO, 'public/models/manifest.json'), 'utf8')) as { quality?: QualityEntry }).quality;
    if (!quality) {
      expect(await page.locator('#quality-note').innerText()).toMatch(/^No quality measured for these model files yet/);
      return;
    }
    const pct = (v: number) => (100 * v).toFixed(1);
    const rows = async (id: string) => page.locator(`#${id} tr[data-setting]`).evaluateAll((trs) => trs.map((tr) => [...tr.children].map((c) => c.textContent)));
    expect(await rows('quality-nfe')).toEqual(quality.nfe_sweep.points.map((p) => [String(p.nfe), `${pct(p.share)}% [${pct(p.ci[0])}–${pct(p.ci[1])}]`, p.variety.toFixed(3)]));
    expect(await rows('quality-omega')).toEqual(quality.omega_sweep.points.map((p) => [String(p.omega), `${pct(p.share)}% [${pct(p.ci[0])}–${pct(p.ci[1])}]`, p.variety.toFixed(3)]));
    const points = await page.locator('#latency-chart .quality-point').evaluateAll((marks) => marks.map((m) => [Number(m.getAttribute('data-nfe')), Number(m.getAttribute('data-share'))]));
    expect(points).toEqual(quality.nfe_sweep.points.map((p) => [p.nfe, p.share]));
    // The chart keeps its latency points beside them, on the same NFE axis.
    const cx = await page.locator('#latency-chart .quality-point').evaluateAll((marks) => marks.map((m) => Number(m.getAttribute('x')) + 3));
    const latencyCx = await page.locator('#latency-chart circle.point').evaluateAll((dots) => Object.fromEntries(dots.map((d) => [d.getAttribute('data-nfe'), Number(d.getAttribute('cx'))])));
    for (const [k, p] of quality.nfe_sweep.points.entries()) if (latencyCx[p.nfe] !== undefined) expect(cx[k]).toBeCloseTo(latencyCx[p.nfe] as number, 3);
    expect(await page.locator('#quality-note').innerText()).toContain(`${quality.pairs} (action, style) pairs × ${quality.seeds} seeds`);
  });

  it('on the desktop: the figure left of the controls, both at the top, the list of known actions not taller than the screen', async () => {
    const viewer = (await page.locator('#viewer').boundingBox())!;
    const side = (await page.locator('.layout > .side').boundingBox())!;
    expect(viewer.x + viewer.width).toBeLessThanOrEqual(side.x);
    expect(Math.abs(viewer.y - side.y)).toBeLessThan(2);
    expect(viewer.height).toBeCloseTo(0.6 * 800, 0);
    await page.locator('#known-list summary').click();
    const list = (await page.locator('#known-list > ul').boundingBox())!;
    console.log(`"What can I type?" open: its list is ${Math.round(list.height)} px tall`);
    expect(list.height).toBeLessThan(800);
    // Every action is still there, reachable by scrolling the list.
    const last = page.locator('#known-list li').last();
    await last.scrollIntoViewIfNeeded();
    expect(await last.isVisible()).toBe(true);
    await page.locator('#known-list summary').click();
  });

  it('"Understood as": the rows in the order of the similarity they show, the chosen action marked, and what the number is said', async () => {
    for (const prompt of ['a person walks forward', 'a person waves the left hand', 'a boxer throws fast jabs']) {
      await generate(page, prompt, 4, 0);
      const rows = await page.locator('#understood ul[aria-label^="Nearest known actions"] li').evaluateAll((items) =>
        items.map((li) => ({ value: Number(li.querySelector('meter')?.textContent), chosen: li.getAttribute('data-chosen') === 'true' })));
      expect(rows).toHaveLength(3);
      const values = rows.map((r) => r.value);
      expect(values).toEqual([...values].sort((a, b) => b - a));
      expect(rows.filter((r) => r.chosen)).toHaveLength(1);
      const chosen = await page.evaluate(() => window.mlct!.lastResult()!.understood!.actions[0]!);
      expect(rows.find((r) => r.chosen)?.value).toBeCloseTo(chosen.similarity, 2);
    }
    expect(await page.locator('#understood-what').innerText()).toMatch(/^Cosine similarity of the prompt to each nearest known action/);
  });

  it('the timeline refuses a segment that would pass 60 s, saying how long one may be', async () => {
    await setValue(page, 'seconds', '9.8');
    for (let i = 0; i < 7; i++) await page.locator('#timeline-add').click();
    expect(await page.locator('#timeline-segments > li').count()).toBe(6);
    expect(await page.locator('#timeline-total').innerText()).toBe(
      '6 segments, 58.8 s of 60 s. Not added: a 9.8 s segment would make 68.6 s; set Seconds to 1.2 s or less, or remove a segment.',
    );
    await setValue(page, 'seconds', '1.2');
    await page.locator('#timeline-add').click();
    expect(await page.locator('#timeline-total').innerText()).toBe('7 segments, 60.0 s of 60 s.');
    expect(await page.locator('#timeline-add').isDisabled()).toBe(true);
    for (let n = 7; n > 0; n--) await page.getByRole('button', { name: `Remove segment ${n}`, exact: true }).click();
    expect(await page.locator('#timeline-segments > li').count()).toBe(0);
  });

  it('a link whose timeline passes 60 s keeps the segments that fit and says what was left out', async () => {
    const timeline = JSON.stringify(Array.from({ length: 41 }, (_, k) => ['a person walks', 1.5, k, 2, 4]));
    const context = await browser.newContext();
    try {
      const linked = await newPage(context, pageErrors);
      await linked.goto(new URL(`?timeline=${encodeURIComponent(timeline)}`, server.url).href);
      await linked.waitForSelector('[data-notice="link"]', { timeout: 60_000 });
      expect(await linked.locator('[data-notice="link"]').innerText()).toBe("The link's timeline lasts 61.5 s, over 60 s: the segment that passes it was left out.");
      expect(await linked.locator('#timeline-segments > li').count()).toBe(40);
      expect(await linked.locator('#timeline-total').innerText()).toBe('40 segments, 60.0 s of 60 s.');
    } finally {
      await context.close();
    }
  });

  it('the time scrubber moves one motion frame (0.05 s) per arrow key', async () => {
    await page.locator('#play').click();
    await page.waitForFunction(() => document.getElementById('play')?.textContent === 'Play');
    await page.locator('#scrub').focus();
    await page.keyboard.press('Home');
    await page.keyboard.press('ArrowRight');
    await page.keyboard.press('ArrowRight');
    expect(Number(await page.locator('#scrub').inputValue())).toBeCloseTo(0.1, 6);
    await page.waitForFunction(() => document.getElementById('clock')?.textContent === '0.10 s');
    await page.locator('#play').click();
  });

  it('Follow is on for a run (the root travels 3 m or more) and off for a wave, until the user sets it', async () => {
    await generate(page, 'a person runs forward', 9.8, 0);
    const travel = await rootTravel(page);
    console.log(`"a person runs forward", 9.8 s: the root travels ${travel.toFixed(2)} m`);
    expect(travel).toBeGreaterThanOrEqual(3);
    await page.waitForFunction(() => (document.getElementById('follow') as HTMLInputElement).checked);
    await generate(page, 'a person waves the right hand', 4, 0);
    expect(await rootTravel(page)).toBeLessThan(3);
    await page.waitForFunction(() => !(document.getElementById('follow') as HTMLInputElement).checked);
    // The user's choice stays: Follow off, then a run.
    await page.locator('#follow').check();
    await page.locator('#follow').uncheck();
    await generate(page, 'a person runs forward', 9.8, 1);
    await page.waitForTimeout(300);
    expect(await page.locator('#follow').isChecked()).toBe(false);
  });

  it('on a 390x844 phone: the figure on the first screen, the prompt too, and Generate brings a new motion into view', async () => {
    const context = await browser.newContext({ viewport: { width: 390, height: 844 }, isMobile: true, hasTouch: true });
    try {
      const phone = await newPage(context, pageErrors);
      await phone.goto(server.url);
      await waitReady(phone);
      await phone.waitForFunction(() => window.mlct?.shownMotion() != null, null, { timeout: 90_000 });
      const viewer = (await phone.locator('#viewer').boundingBox())!;
      const prompt = (await phone.locator('#prompt').boundingBox())!;
      console.log(`phone 390x844: viewer top at y = ${Math.round(viewer.y)} px, ${Math.round(viewer.height)} px tall; prompt bottom at ${Math.round(prompt.y + prompt.height)} px`);
      expect(viewer.y).toBeLessThan(400);
      expect(prompt.y + prompt.height).toBeLessThanOrEqual(844);
      // Scrolled down to the Generate button: the figure is out of sight when it is pressed.
      await phone.locator('#generate').evaluate((button) => button.scrollIntoView({ block: 'start' }));
      expect(await phone.evaluate(() => document.getElementById('viewer')!.getBoundingClientRect().bottom)).toBeLessThan(0);
      await setValue(phone, 'seed', '77');
      await phone.locator('#generate').tap();
      await waitForShown(phone, { seed: 77 });
      const after = await phone.evaluate(() => {
        const box = document.getElementById('viewer')!.getBoundingClientRect();
        return { top: box.top, bottom: box.bottom };
      });
      // Whole within the screen (a scroll position may fall between device pixels).
      expect(after.top).toBeGreaterThan(-1);
      expect(after.bottom).toBeLessThan(845);
    } finally {
      await context.close();
    }
  });

  it('raised no uncaught page errors', () => {
    expect(pageErrors).toEqual([]);
  });
});
