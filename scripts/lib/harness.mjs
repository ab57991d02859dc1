/**
 * Shared by the browser e2e test and the web benchmark: build the site, serve
 * it with the cross-origin isolation headers (vite preview, free port) and
 * drive Debian's Chromium through playwright-core, so the browser dies with us.
 */
import { existsSync } from 'node:fs';
import { dirname, join, resolve } from 'node:path';
import { fileURLToPath } from 'node:url';

export const REPO = resolve(dirname(fileURLToPath(import.meta.url)), '../..');
export const DIST = join(REPO, 'web/dist');
/** Same rule as vite.config.ts: the folder whose models/ the site ships. */
export const PUBLIC_DIR = resolve(process.env.MLCT_PUBLIC_DIR ?? join(REPO, 'public'));
export const CHROMIUM_PATH = process.env.CHROMIUM_PATH ?? '/usr/bin/chromium';

/** Flags measured to work headless on this kind of machine (docs/TOOLCHAIN.md). */
export const CHROMIUM_ARGS = [
  '--no-sandbox',
  '--disable-gpu',
  '--enable-unsafe-swiftshader',
  '--disable-quic',
  '--no-first-run',
  '--disable-background-networking',
  '--disable-component-update',
  '--disable-sync',
];

/** Null when the exported models are in place, else what to run. */
export function modelsProblem() {
  const manifest = join(PUBLIC_DIR, 'models/manifest.json');
  return existsSync(manifest) ? null : `${manifest} is absent: run the export (python -m export.export_onnx) first`;
}

/** Null when Chromium is usable, else the exact fix. */
export function chromiumProblem() {
  return existsSync(CHROMIUM_PATH) ? null : `chromium not found at ${CHROMIUM_PATH}: apt-get update && apt-get install -y chromium (or set CHROMIUM_PATH)`;
}

/** `vite build` of web/ into web/dist/ (public/models/ included). */
export async function buildSite() {
  const { build } = await import('vite');
  await build({ configFile: join(REPO, 'vite.config.ts'), logLevel: 'warn' });
}

/** Serves web/dist with COOP/COEP on a free port; returns { url, close }. */
export async function startPreview() {
  const { preview } = await import('vite');
  const server = await preview({
    configFile: join(REPO, 'vite.config.ts'),
    logLevel: 'warn',
    preview: { port: 0, strictPort: false, host: '127.0.0.1' },
  });
  const url = server.resolvedUrls?.local[0];
  if (!url) throw new Error('vite preview did not report a URL');
  return { url, close: () => server.close() };
}

/** Headless Chromium via playwright's launch (temporary profile, killed with the driver). */
export async function launchChromium() {
  const problem = chromiumProblem();
  if (problem) throw new Error(problem);
  const { chromium } = await import('playwright-core');
  return chromium.launch({ executablePath: CHROMIUM_PATH, headless: true, args: CHROMIUM_ARGS });
}
