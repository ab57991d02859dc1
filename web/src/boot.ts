/**
 * The page's first script (index.html): starts the inference worker, ORT's WASM start-up and
 * the manifest request, and sends the manifest to the worker as soon as it arrives, so the
 * model downloads begin before the page's own bundle (three.js, the UI) has even been fetched.
 * Then it loads main.ts, which takes over what was started here (earlyBoot()).
 * Kept small on purpose: everything it imports is on the path to the first download.
 */
import { inferenceWorker } from './inferenceWorker';
import { MotionClient, type ClientEvents } from './client';
import type { EarlyBoot } from './earlyBoot';
import { loadManifest } from './loadManifest';
import { readSettings } from './settings';

/** Holds the worker's events until the page attaches its handlers (the load panel needs the manifest first). */
function forwarder(): { events: ClientEvents; attach(target: ClientEvents): void } {
  let target: ClientEvents | null = null;
  const queue: ((t: ClientEvents) => void)[] = [];
  const send = (call: (t: ClientEvents) => void) => (target ? call(target) : void queue.push(call));
  return {
    events: {
      onProgress: (file, loaded, total) => send((t) => t.onProgress(file, loaded, total)),
      onFileStage: (file, stage, note) => send((t) => t.onFileStage?.(file, stage, note)),
      onReady: (runtime, load) => send((t) => t.onReady(runtime, load)),
      onLoadError: (message, faults) => send((t) => t.onLoadError(message, faults)),
    },
    attach(next) {
      target = next;
      for (const call of queue.splice(0)) call(next);
    },
  };
}

function boot(): EarlyBoot {
  const settings = readSettings(location.search, navigator.hardwareConcurrency);
  const forward = forwarder();
  const client = new MotionClient(inferenceWorker, forward.events);
  // Builds ship ORT's runtime files under ort/ (vite.config.ts); the dev server serves them itself.
  const wasmPaths = __MLCT_ORT_DIR__ ? new URL(__MLCT_ORT_DIR__, document.baseURI).href : undefined;
  client.startRuntime(settings.backend, settings.threads, wasmPaths);
  const manifest = loadManifest(new URL('models/manifest.json', document.baseURI)).then((m) => {
    client.init(m, new URL('models/', document.baseURI).href, settings.backend, settings.threads, wasmPaths, { stallMs: settings.stallMs });
    return m;
  });
  manifest.catch(() => undefined); // main.ts reports it
  return { client, settings, wasmPaths, manifest, attach: forward.attach };
}

try {
  window.mlctBoot = boot();
} catch (error) {
  window.mlctBoot = { error };
}
void import('./main');
