/**
 * ORT sessions that live in another worker, behind the same ModelSession interface.
 *
 * Why: building a session blocks its thread for hundreds of ms (ORT parses, optimises and
 * constant-folds the graph synchronously), and a download read on a blocked thread stalls:
 * measured on fresh pages, the 24 MB text encoder, fetched in the inference worker while
 * that worker built the other sessions, was often verified only after all of them. So a
 * helper worker downloads, verifies (assets.ts, same sha256 check) and builds the text
 * encoder on its own thread, in parallel with the inference worker's other three.
 * pipeline.ts cannot tell the difference: run(feeds) still resolves with Float32Arrays.
 *
 * This file is pure message plumbing (no ORT, no Worker constructor, no fetch of its own),
 * so it runs in Node tests over a MessageChannel. Host side: `serveSessions`; client: `RemoteRuntime`.
 */
import { AssetError, type AssetFault, type AssetSpec, type AssetStage, type DownloadPolicy, type LoadedAsset, type LoadOptions, type ProgressListener } from '../assets';
import { webGraphSession } from './modelSession';
import type { ModelSession, Runtime, RuntimeInfo, RuntimeOptions, TensorData } from './session';
import type { WebGraphEntry } from './webGraph';

/** The one side of a Worker, DedicatedWorkerGlobalScope or MessagePort that this file uses. */
export interface MessageEnd {
  postMessage(message: unknown, transfer: Transferable[]): void;
  onmessage: ((event: MessageEvent) => void) | null;
}

export type HelperRequest =
  | { readonly type: 'runtime'; readonly options: RuntimeOptions }
  | {
      /** Download + verify `spec.file` under `baseUrl`, then build its session. */
      readonly type: 'load';
      readonly id: number;
      readonly baseUrl: string;
      readonly spec: AssetSpec;
      /** The file's web form (runtime/webGraph.ts), used where modelSession.ts would use it. */
      readonly webGraph?: WebGraphEntry;
      readonly fixedDimensions: Readonly<Record<string, number>>;
      readonly policy?: DownloadPolicy;
    }
  | { readonly type: 'run'; readonly id: number; readonly session: number; readonly feeds: Readonly<Record<string, TensorData>> }
  | { readonly type: 'release'; readonly id: number; readonly session: number };

export type HelperResponse =
  | { readonly type: 'runtime-ready'; readonly info: RuntimeInfo; readonly runtimeMs: number }
  | { readonly type: 'progress'; readonly id: number; readonly file: string; readonly loadedBytes: number; readonly totalBytes: number }
  /** A download stage (assets.ts), or "building" once the file is verified and its session is being made. */
  | { readonly type: 'stage'; readonly id: number; readonly file: string; readonly stage: AssetStage | 'building'; readonly note?: string }
  /** The session's handle is the id of the "load" request. */
  | {
      readonly type: 'created';
      readonly id: number;
      readonly inputNames: readonly string[];
      readonly outputNames: readonly string[];
      readonly fromCache: boolean;
      readonly fetchMs: number;
      readonly hashMs: number;
      readonly sessionMs: number;
    }
  | { readonly type: 'ran'; readonly id: number; readonly outputs: Record<string, Float32Array> }
  | { readonly type: 'released'; readonly id: number }
  /** id absent: the runtime itself failed to start, so every request fails. asset: the file was bad. */
  | { readonly type: 'failed'; readonly id?: number; readonly message: string; readonly asset?: { readonly file: string; readonly fault: AssetFault; readonly detail: string } };

/** What the host needs besides ORT: assets.ts's loadAsset with the Cache Storage already chosen. */
export interface HostDeps {
  startRuntime(options: RuntimeOptions): Promise<Runtime>;
  loadAsset(baseUrl: string, spec: AssetSpec, options: LoadOptions): Promise<LoadedAsset>;
}

const messageOf = (error: unknown): string => (error instanceof Error ? error.message : String(error));

/**
 * Host side (the helper worker): starts a runtime on the first "runtime" request and answers
 * load/run/release. Requests that arrive before the runtime is up wait for it.
 */
export function serveSessions(end: MessageEnd, deps: HostDeps): void {
  let runtime: Promise<Runtime> | null = null;
  const sessions = new Map<number, ModelSession>();
  const reply = (message: HelperResponse, transfer: Transferable[] = []): void => end.postMessage(message, transfer);

  const handle = async (request: Exclude<HelperRequest, { type: 'runtime' }>): Promise<void> => {
    if (!runtime) throw new Error('the session helper got a request before "runtime"');
    switch (request.type) {
      case 'load': {
        const { id, spec } = request;
        const t0 = performance.now();
        // The download overlaps this worker's ORT start-up.
        const onStage = (file: string, stage: AssetStage | 'building', note?: string): void => reply({ type: 'stage', id, file, stage, ...(note !== undefined ? { note } : {}) });
        const options = { onProgress: progressSender(id, reply), onStage, ...(request.policy ? { policy: request.policy } : {}) };
        const [asset, graph] = await Promise.all([
          deps.loadAsset(request.baseUrl, spec, options),
          request.webGraph ? deps.loadAsset(request.baseUrl, request.webGraph, options) : null,
        ]);
        const fetchMs = performance.now() - t0;
        const rt = await runtime;
        onStage(spec.file, 'building');
        const t1 = performance.now();
        const session = await (webGraphSession(rt, spec.file, asset.bytes, request.webGraph, graph?.bytes ?? null) ??
          rt.createSession(spec.file, asset.bytes, request.fixedDimensions));
        sessions.set(id, session);
        const { fromCache, hashMs } = asset;
        reply({ type: 'created', id, inputNames: session.inputNames, outputNames: session.outputNames, fromCache, fetchMs, hashMs, sessionMs: performance.now() - t1 });
        return;
      }
      case 'run': {
        await runtime;
        const session = sessions.get(request.session);
        if (!session) throw new Error(`the session helper has no session ${request.session}`);
        const outputs = await session.run(request.feeds);
        // Each output is a fresh copy (session.ts slices it), so its buffer can move.
        reply({ type: 'ran', id: request.id, outputs }, Object.values(outputs).map((a) => a.buffer as ArrayBuffer));
        return;
      }
      case 'release': {
        const session = sessions.get(request.session);
        sessions.delete(request.session);
        await session?.release();
        reply({ type: 'released', id: request.id });
        return;
      }
    }
  };

  end.onmessage = (event: MessageEvent<HelperRequest>) => {
    const request = event.data;
    if (request.type === 'runtime') {
      if (runtime) return; // ORT's settings are global per worker: the first request wins
      const t0 = performance.now();
      const started = deps.startRuntime(request.options);
      runtime = started;
      started.then(
        (rt) => reply({ type: 'runtime-ready', info: rt.info, runtimeMs: performance.now() - t0 }),
        (error: unknown) => reply({ type: 'failed', message: messageOf(error) }),
      );
      return;
    }
    handle(request).catch((error: unknown) => {
      const asset = error instanceof AssetError ? { file: error.file, fault: error.fault, detail: error.detail } : undefined;
      reply({ type: 'failed', id: request.id, message: messageOf(error), ...(asset ? { asset } : {}) });
    });
  };
}

/** Forwards download progress at most every 2 % of the file (and at its end). */
function progressSender(id: number, reply: (message: HelperResponse) => void): ProgressListener {
  let last = 0;
  return (file, loadedBytes, totalBytes) => {
    if (loadedBytes < totalBytes && loadedBytes - last < totalBytes / 50) return;
    last = loadedBytes;
    reply({ type: 'progress', id, file, loadedBytes, totalBytes });
  };
}

/** A ModelSession in the helper, plus how its file was fetched and how long the build took. */
export interface RemoteSession extends ModelSession {
  readonly fromCache: boolean;
  readonly fetchMs: number;
  readonly hashMs: number;
  readonly sessionMs: number;
}

interface Pending {
  resolve(message: HelperResponse): void;
  reject(error: Error): void;
  events?: SessionLoadEvents;
}

/** What the caller hears while the helper downloads and builds a session. */
export interface SessionLoadEvents {
  readonly onProgress?: ProgressListener;
  readonly onStage?: (file: string, stage: AssetStage | 'building', note?: string) => void;
  readonly policy?: DownloadPolicy;
}

/**
 * Client side (the inference worker). Every call rejects once the helper is known to be
 * broken (runtime failed, or `fail()` from the Worker's error event), so the caller can
 * fall back to building the session itself. A bad file rejects with an AssetError, as
 * loadAsset would have in the caller's own worker.
 */
export class RemoteRuntime {
  /** Resolves when the helper's runtime is up; rejects if it failed. */
  readonly ready: Promise<{ readonly info: RuntimeInfo; readonly runtimeMs: number }>;
  private nextId = 1;
  private readonly pending = new Map<number, Pending>();
  private broken: Error | null = null;
  private settleReady: { resolve(value: { info: RuntimeInfo; runtimeMs: number }): void; reject(error: Error): void } | null = null;

  constructor(private readonly end: MessageEnd, options: RuntimeOptions) {
    this.ready = new Promise((resolve, reject) => (this.settleReady = { resolve, reject }));
    this.ready.catch(() => undefined); // callers see the failure through their own calls
    end.onmessage = (event: MessageEvent<HelperResponse>) => this.receive(event.data);
    this.send({ type: 'runtime', options });
  }

  /** Marks the helper dead (e.g. its script failed to load): everything pending and later rejects. */
  fail(error: Error): void {
    if (this.broken) return;
    this.broken = error;
    this.settleReady?.reject(error);
    for (const waiter of this.pending.values()) waiter.reject(error);
    this.pending.clear();
  }

  /** Sent at once: the helper downloads while its ORT still starts. */
  async loadSession(
    baseUrl: string,
    spec: AssetSpec & { readonly web_graph?: WebGraphEntry },
    fixedDimensions: Readonly<Record<string, number>> = {},
    events: SessionLoadEvents = {},
  ): Promise<RemoteSession> {
    const id = this.nextId++;
    const plainSpec: AssetSpec = { file: spec.file, bytes: spec.bytes, sha256: spec.sha256 };
    const policy = events.policy ? { policy: { stallMs: events.policy.stallMs, attempts: events.policy.attempts } } : {};
    const graph = spec.web_graph ? { webGraph: spec.web_graph } : {};
    const reply = await this.request({ type: 'load', id, baseUrl, spec: plainSpec, ...graph, fixedDimensions: { ...fixedDimensions }, ...policy }, events);
    if (reply.type !== 'created') throw new Error(`session helper: unexpected "${reply.type}" reply to "load"`);
    return this.sessionProxy(id, reply);
  }

  private sessionProxy(session: number, created: Extract<HelperResponse, { type: 'created' }>): RemoteSession {
    return {
      inputNames: created.inputNames,
      outputNames: created.outputNames,
      fromCache: created.fromCache,
      fetchMs: created.fetchMs,
      hashMs: created.hashMs,
      sessionMs: created.sessionMs,
      // The helper's session.ts queues runs, so overlapping calls are safe here too.
      run: async (feeds) => {
        const reply = await this.request({ type: 'run', id: this.nextId++, session, feeds });
        if (reply.type !== 'ran') throw new Error(`session helper: unexpected "${reply.type}" reply to "run"`);
        return reply.outputs;
      },
      release: async () => {
        await this.request({ type: 'release', id: this.nextId++, session });
      },
    };
  }

  private request(message: Extract<HelperRequest, { id: number }>, events?: SessionLoadEvents): Promise<HelperResponse> {
    if (this.broken) return Promise.reject(this.broken);
    return new Promise((resolve, reject) => {
      this.pending.set(message.id, { resolve, reject, ...(events ? { events } : {}) });
      this.send(message);
    });
  }

  private send(message: HelperRequest): void {
    try {
      this.end.postMessage(message, []);
    } catch (error) {
      this.fail(new Error(`session helper: could not post "${message.type}" (${messageOf(error)})`));
    }
  }

  private receive(message: HelperResponse): void {
    if (message.type === 'runtime-ready') {
      this.settleReady?.resolve({ info: message.info, runtimeMs: message.runtimeMs });
      return;
    }
    if (message.type === 'failed' && message.id === undefined) {
      this.fail(new Error(`session helper: onnxruntime did not start (${message.message})`));
      return;
    }
    const waiter = this.pending.get(message.id as number);
    if (!waiter) return;
    if (message.type === 'progress') {
      waiter.events?.onProgress?.(message.file, message.loadedBytes, message.totalBytes);
      return;
    }
    if (message.type === 'stage') {
      waiter.events?.onStage?.(message.file, message.stage, message.note);
      return;
    }
    this.pending.delete(message.id as number);
    if (message.type !== 'failed') waiter.resolve(message);
    else if (message.asset) waiter.reject(new AssetError(message.asset.file, message.asset.fault, message.asset.detail));
    else waiter.reject(new Error(message.message));
  }
}
