/**
 * Starts the session helper worker (sessionWorker.ts) from inside the inference worker.
 * Returns null where that cannot work, so worker.ts then builds every session itself:
 * no nested Worker constructor (older browsers, Node), or the constructor throws.
 * A helper that fails later (script error, ORT start-up error) makes its RemoteRuntime
 * reject, and worker.ts falls back the same way.
 */
import { RemoteRuntime } from './runtime/remote';
import type { RuntimeOptions } from './runtime/session';

export interface SessionHelper {
  readonly runtime: RemoteRuntime;
  /** Ends the helper worker (after a failure, or if it is not needed after all). */
  terminate(): void;
}

/**
 * A helper whose ORT has not started by then is given up (its sessions are built in the
 * inference worker): a hang would otherwise hold the page's load forever. ORT's start-up
 * measured 0.5-1 s on a loaded 2-core machine.
 */
const START_TIMEOUT_MS = 15_000;

export function startSessionHelper(options: RuntimeOptions): SessionHelper | null {
  if (typeof Worker === 'undefined') return null;
  let worker: Worker;
  try {
    // Vite bundles nested workers written this way, in dev and in builds.
    worker = new Worker(new URL('./sessionWorker.ts', import.meta.url), { type: 'module', name: 'mlct-session-helper' });
  } catch {
    return null;
  }
  const runtime = new RemoteRuntime(worker, options);
  worker.onerror = (event) => {
    event.preventDefault();
    runtime.fail(new Error(`session helper worker failed: ${event.message || 'script error'}`));
  };
  worker.onmessageerror = () => runtime.fail(new Error('session helper worker sent a message that could not be read'));
  const timer = setTimeout(() => runtime.fail(new Error(`session helper: onnxruntime did not start within ${START_TIMEOUT_MS / 1000} s`)), START_TIMEOUT_MS);
  runtime.ready.then(() => clearTimeout(timer), () => clearTimeout(timer));
  return { runtime, terminate: () => worker.terminate() };
}
