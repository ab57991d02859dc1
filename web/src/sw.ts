/**
 * Service worker: keeps the page's own files so that a visited demo opens offline.
 * Built to sw.js beside index.html (vite.config.ts fills PRECACHE with the build's file
 * names). Self-contained on purpose: with no imports it runs as a classic script in every
 * browser. The model files are not kept here: the inference worker keeps the verified ones
 * in its own cache (assets.ts), so holding them twice would double the storage.
 *
 * Navigations and models/*.json: network first (an update reaches the user at once), the
 * stored copy when offline. Everything else listed: the stored copy (the names carry a
 * content hash). onnxruntime's WebGPU build is stored the first time it is used.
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

self.addEventListener('install', (event) => {
  event.waitUntil(
    (async () => {
      const cache = await caches.open(CACHE);
      await cache.addAll(PRECACHE.map(scope));
      await self.skipWaiting();
    })(),
  );
});

self.addEventListener('activate', (event) => {
  event.waitUntil(
    (async () => {
      for (const name of await caches.keys()) if (name.startsWith(CACHE_PREFIX) && name !== CACHE) await caches.delete(name);
      await self.clients.claim();
    })(),
  );
});

async function networkFirst(request: Request): Promise<Response> {
  const cache = await caches.open(CACHE);
  try {
    const response = await fetch(request);
    if (response.ok && request.method === 'GET') await cache.put(stripSearch(request), response.clone());
    return response;
  } catch (error) {
    // A navigation to index.html itself finds the page stored under the folder's URL.
    const stored = (await cache.match(request, { ignoreSearch: true, ignoreVary: true })) ?? (request.mode === 'navigate' ? await cache.match(scope('./')) : undefined);
    if (stored) return stored;
    throw error;
  }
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
