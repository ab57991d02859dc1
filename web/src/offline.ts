/**
 * Registers the service worker (sw.ts, built to sw.js beside index.html) so that a visited
 * demo opens offline. Only in builds (vite.config.ts sets the flag; import.meta.env.PROD would
 * be false in a build made under a test runner): the dev server's modules change on every edit.
 * Registered as the page starts, so that a reload offline during the first load gets the
 * worker's own offline page; the site's files are stored only once the models are ready
 * (storeForOffline), so that those downloads (mostly answered by the HTTP cache) never compete
 * with the first load.
 */
declare const __MLCT_SERVICE_WORKER__: boolean;

export interface OfflineSupport {
  /** Asks the service worker to store the site's files; true once stored, false where there is none. */
  storeForOffline(): Promise<boolean>;
}

export function registerOfflineSupport(): OfflineSupport {
  if (!__MLCT_SERVICE_WORKER__ || !('serviceWorker' in navigator)) return { storeForOffline: () => Promise.resolve(false) };
  const registered = navigator.serviceWorker.register(new URL('sw.js', document.baseURI).href).then(
    () => true,
    // A private window or a plain-http origin refuses it; the page still works online.
    () => false,
  );
  return {
    async storeForOffline() {
      if (!(await registered)) return false;
      const worker = (await navigator.serviceWorker.ready).active;
      if (!worker) return false;
      return new Promise<boolean>((resolve) => {
        // The worker answers this page (its client) with a "stored" message.
        navigator.serviceWorker.addEventListener('message', function heard(event: MessageEvent<{ type?: string; stored?: boolean }>) {
          if (event.data?.type !== 'stored') return;
          navigator.serviceWorker.removeEventListener('message', heard);
          resolve(event.data.stored === true);
        });
        navigator.serviceWorker.startMessages();
        worker.postMessage({ type: 'store' });
      });
    },
  };
}
