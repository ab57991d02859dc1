/**
 * Session helper worker, started by the inference worker (worker.ts, via sessionHelper.ts):
 * downloads, verifies, builds and runs the sessions it is sent, on its own thread, so that
 * the text encoder's download and build overlap the other models'. Protocol: runtime/remote.ts.
 */
/// <reference lib="webworker" />
import { loadAsset, openModelCache } from './assets';
import { serveSessions } from './runtime/remote';
import { initRuntime } from './runtime/session';

declare const self: DedicatedWorkerGlobalScope;

const cacheReady = openModelCache();

serveSessions(self, {
  startRuntime: initRuntime,
  loadAsset: async (baseUrl, spec, options) => loadAsset(baseUrl, spec, await cacheReady, options),
});
