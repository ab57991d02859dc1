/**
 * Service worker: keeps the page's own files so that a visited demo opens offline, and answers
 * a page of its own for a visit offline before the first one finished.
 * Built to sw.js beside index.html (vite.config.ts fills PRECACHE with the build's file
 * names). Self-contained on purpose: with no imports it runs as a classic script in every
 * browser. The model files are not kept here: the inference worker keeps the verified ones
 * in its own cache (assets.ts), so holding them twice would double the storage.
 *
 * Navigations and models/*.json: network first (an update reaches the user at once), the
 * stored copy when offline. Everything else listed: the stored copy (the names carry a
 * content hash). onnxruntime's WebGPU build is stored the first time it is used.
 *
 * Cross-origin isolation: a worker's script must carry the page's Cross-Origin-Embedder-Policy,
 * so a copy stored while the server sent other isolation headers would stop the page's workers.
 * The isolation headers of the stored page are compared with each page that comes from the
 * network; when they differ, every stored copy is dropped and fetched again with the new ones.
 */
/// <reference lib="webworker" />
// A module for the type checker (its own `self`); the build emits no import or export for it.
export {};
declare const self: ServiceWorkerGlobalScope;

const PRECACHE: readonly string[] = JSON.parse('__MLCT_PRECACHE__') as string[];
const CACHE_PREFIX = 'mlct-shell-';

/** A short hash of the file list: a new build (new hashed names) gets a new cache, and the old one goes. */
function listHash(names: readonly string[]): string {
  let h = 2166136261;
  for (const ch of names.join('\n')) h = Math.imul(h ^ ch.charCodeAt(0), 16777619) >>> 0;
  return h.toString(36);
}

const CACHE = `${CACHE_PREFIX}${listHash(PRECACHE)}`;
const scope = (path: string): string => new URL(path, self.registration.scope).href;

/** The headers that decide whether a page is cross-origin isolated, and whether its workers may start. */
const ISOLATION_HEADERS = ['Cross-Origin-Opener-Policy', 'Cross-Origin-Embedder-Policy'] as const;
/** Where the isolation headers of the stored files are kept (not a real file of the site). */
const ISOLATION_KEY = '__mlct-isolation';

const isolationOf = (response: Response): string => ISOLATION_HEADERS.map((name) => response.headers.get(name) ?? '').join('\n');

/**
 * Registered as the page starts (so that a reload offline finds this worker), it stores the
 * site's files only when the page says its models are ready ("store" message), so that these
 * downloads never compete with the first load. An update (an older version's files are stored)
 * stores them at once: the visitor has had the models before.
 */
self.addEventListener('install', (event) => {
  event.waitUntil(
    (async () => {
      if ((await caches.keys()).some((name) => name.startsWith(CACHE_PREFIX) && name !== CACHE)) await store();
      await self.skipWaiting();
    })(),
  );
});

async function store(): Promise<void> {
  const cache = await caches.open(CACHE);
  await cache.addAll(PRECACHE.map(scope));
}

self.addEventListener('message', (event) => {
  if ((event.data as { type?: unknown } | null)?.type !== 'store') return;
  const reply = (stored: boolean) => event.source?.postMessage({ type: 'stored', stored });
  event.waitUntil(store().then(() => reply(true), () => reply(false)));
});

/**
 * A page fetched from the network whose isolation headers differ from those the stored files
 * came with (the last page's, else those of the page stored at install): the stored files go,
 * and the page's next requests fetch them again, with the new headers.
 */
async function followIsolation(cache: Cache, page: Response): Promise<Cache> {
  const now = isolationOf(page);
  const marker = await cache.match(scope(ISOLATION_KEY));
  const installed = marker ? undefined : await cache.match(scope('./'));
  const before = marker ? await marker.text() : installed ? isolationOf(installed) : null;
  if (before === now) return cache;
  if (before !== null) {
    await caches.delete(CACHE);
    cache = await caches.open(CACHE);
  }
  await cache.put(scope(ISOLATION_KEY), new Response(now));
  return cache;
}

self.addEventListener('activate', (event) => {
  event.waitUntil(
    (async () => {
      for (const name of await caches.keys()) if (name.startsWith(CACHE_PREFIX) && name !== CACHE) await caches.delete(name);
      await self.clients.claim();
    })(),
  );
});

async function networkFirst(request: Request): Promise<Response> {
  let cache = await caches.open(CACHE);
  try {
    const response = await fetch(request);
    // Settled before the page gets its response, so none of its scripts comes from a stale copy.
    if (response.ok && request.mode === 'navigate') cache = await followIsolation(cache, response);
    if (response.ok && request.method === 'GET') await cache.put(stripSearch(request), response.clone());
    return response;
  } catch (error) {
    // A navigation to index.html itself finds the page stored under the folder's URL.
    const stored = (await cache.match(request, { ignoreSearch: true, ignoreVary: true })) ?? (request.mode === 'navigate' ? await cache.match(scope('./')) : undefined);
    if (stored) return stored;
    if (request.mode === 'navigate') return offlinePage();
    throw error;
  }
}

/** Offline before the site's files were stored (the first visit ended before "Models ready"). */
function offlinePage(): Response {
  const html = `<!doctype html>
<html lang="en"><head><meta charset="utf-8"><meta name="viewport" content="width=device-width, initial-scale=1">
<title>MLCT Web: offline</title>
<style>body{font-family:system-ui,sans-serif;background:#111418;color:#e6e9ee;margin:0;padding:1rem;max-width:40rem}
button{font:inherit;min-height:24px;padding:.25rem .6rem;background:#1e5a8c;color:#e6e9ee;border:1px solid #3a4656;border-radius:4px}</style>
</head><body><header><h1>MLCT Web</h1></header><main>
<p id="offline">You are offline, and this device does not have the demo yet: its first visit ended before the models were ready, so nothing was kept for offline use.</p>
<p>Connect to the internet, then reload. Once the models have loaded, the demo opens offline too.</p>
<button type="button" onclick="location.reload()">Reload</button>
</main></body></html>`;
  return new Response(html, { status: 503, headers: { 'Content-Type': 'text/html; charset=utf-8' } });
}

async function storedFirst(request: Request): Promise<Response> {
  const cache = await caches.open(CACHE);
  const stored = await cache.match(request, { ignoreSearch: true, ignoreVary: true });
  if (stored) return stored;
  const response = await fetch(request);
  if (response.ok) await cache.put(stripSearch(request), response.clone());
  return response;
}

/** Stored under the URL without its query, so ?threads=2 and ?seed=… share one copy. */
function stripSearch(request: Request): string {
  const url = new URL(request.url);
  url.search = '';
  return url.href;
}

self.addEventListener('fetch', (event) => {
  const { request } = event;
  if (request.method !== 'GET') return;
  const url = new URL(request.url);
  if (url.origin !== self.location.origin || !url.href.startsWith(self.registration.scope)) return;
  const path = url.href.slice(self.registration.scope.length);
  if (request.mode === 'navigate' || /^models\/[^/]+\.json$/.test(path)) return event.respondWith(networkFirst(request));
  if (PRECACHE.includes(path) || path.startsWith('ort/')) event.respondWith(storedFirst(request));
});
