/** What the e2e files share: a page that records its uncaught errors, and the waits on the status line. */
import type { BrowserContext, Page } from 'playwright-core';

/** A new page in `context` whose uncaught errors are pushed to `errors`. */
export async function newPage(context: BrowserContext, errors: string[]): Promise<Page> {
  const page = await context.newPage();
  page.on('pageerror', (error) => errors.push(error.message));
  return page;
}

export async function waitReady(page: Page, timeout = 90_000): Promise<void> {
  await page.waitForFunction(() => /Models ready/.test(document.getElementById('status')?.textContent ?? ''), null, { timeout });
}

/** Waits for a shown motion whose params match `params` (every key given). */
export async function waitForShown(page: Page, params: Record<string, unknown>, timeout = 90_000): Promise<void> {
  await page.waitForFunction((want) => {
    const shown = window.mlct?.shownMotion()?.params as Record<string, unknown> | undefined;
    return shown !== undefined && Object.entries(want).every(([key, value]) => shown[key] === value);
  }, params, { timeout });
}
