/**
 * Registers the service worker (sw.ts, built to sw.js beside index.html) so that a visited
 * demo opens offline. Only in builds (vite.config.ts sets the flag; import.meta.env.PROD would
 * be false in a build made under a test runner): the dev server's modules change on every edit.
 * Registered once the models are ready, so that its own downloads (the page's files and
 * onnxruntime's, mostly answered by the HTTP cache) never compete with the first load.
 */
declare const __MLCT_SERVICE_WORKER__: boolean;

export function registerOfflineSupport(): void {
  if (!__MLCT_SERVICE_WORKER__ || !('serviceWorker' in navigator)) return;
  navigator.serviceWorker.register(new URL('sw.js', document.baseURI).href).catch(() => {
    // A private window or a plain-http origin refuses it; the page still works online.
  });
}
