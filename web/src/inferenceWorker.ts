/**
 * The inference worker (worker.ts) as the client starts it. Imported by URL (Vite's ?worker&url)
 * rather than through `new Worker(new URL(...))`, so that the page also knows the script's URL:
 * a worker that fails to load says nothing, and fetching the script again finds out why.
 */
import type { WorkerSource } from './client';
import workerScript from './worker.ts?worker&url';

export const inferenceWorker: WorkerSource = {
  url: new URL(workerScript, import.meta.url).href,
  create: () => new Worker(workerScript, { type: 'module' }),
};
