/**
 * Page-side handle on the inference worker. Each call gets a fresh generation
 * id and resolves with its result, or null once a newer call superseded it,
 * so callers simply ignore nulls and never render stale motion.
 */
import { DOWNLOAD_ATTEMPTS } from './assets';
import type { Manifest } from './manifest';
import type { FileStage, GenerateParams, LoadFault, LoadReport, SweepPoint, WorkerRequest, WorkerResponse } from './protocol';
import type { BackendChoice, RuntimeInfo } from './runtime/session';

export type GenerateResult = Extract<WorkerResponse, { type: 'result' }>;
export type TimelineResult = Extract<WorkerResponse, { type: 'timeline-result' }>;

export interface ClientEvents {
  onProgress(file: string, loadedBytes: number, totalBytes: number): void;
  onFileStage?(file: string, stage: FileStage, note: string | undefined): void;
  onReady(runtime: RuntimeInfo, load: LoadReport): void;
  /** A failure not tied to one request: the models could not be loaded; `faults` lists every file at fault. */
  onLoadError(message: string, faults: readonly LoadFault[]): void;
}

/** A latency sweep's answer: every NFE asked for, or those measured before `stopped` says what ended it. */
export interface SweepOutcome {
  readonly points: readonly SweepPoint[];
  readonly stopped: string | null;
}

export class WorkerError extends Error {
  constructor(message: string, readonly file: string | undefined) {
    super(message);
    this.name = 'WorkerError';
  }
}

interface Waiter {
  resolve(value: WorkerResponse | null): void;
  reject(error: Error): void;
}

/** How the client starts a worker: a fresh one on every call, and the URL of its script (for diagnosis). */
export interface WorkerSource {
  create(): Worker;
  /** The built worker script's URL, fetched again to say why the worker did not start. */
  readonly url: string;
}

export class MotionClient {
  private nextId = 1;
  private readonly waiting = new Map<number, Waiter>();
  /** Newest generation id, shared with the worker where SharedArrayBuffer exists. */
  private readonly latestId: Int32Array | null =
    globalThis.crossOriginIsolated === true && typeof SharedArrayBuffer !== 'undefined' ? new Int32Array(new SharedArrayBuffer(4)) : null;
  private worker: Worker;
  /** What started the runtime and the load, sent again to a fresh worker. */
  private started: WorkerRequest[] = [];
  /**
   * The next Retry needs a fresh worker: this one never started, or its runtime failed (a failed
   * module import stays failed in the worker that made it, and onnxruntime keeps its failed start).
   */
  private freshWorkerNeeded = false;

  constructor(private readonly source: WorkerSource, private readonly events: ClientEvents) {
    this.worker = this.spawn();
  }

  private spawn(): Worker {
    const worker = this.source.create();
    worker.onmessage = (event: MessageEvent<WorkerResponse>) => this.receive(event.data);
    worker.onerror = (event) => {
      if (worker !== this.worker) return;
      this.freshWorkerNeeded = true;
      // A script that failed to load or to start gives an Event with no message; the reason is found by fetching it.
      const known = event instanceof ErrorEvent && event.message ? event.message : null;
      void (known ? Promise.resolve(`the inference worker stopped: ${known}: press Retry`) : explainWorkerFailure(this.source.url)).then((message) => {
        if (worker !== this.worker) return;
        this.events.onLoadError(message, [{ message, restart: true }]);
      });
    };
    return worker;
  }

  /**
   * Optional, before init(): starts onnxruntime's WASM start-up now, e.g. while the page
   * still fetches the manifest. init() must then pass the same settings.
   */
  startRuntime(backend: BackendChoice, threads: number, wasmPaths?: string): void {
    this.start({ type: 'runtime', backend, threads, ...(wasmPaths ? { wasmPaths } : {}) });
  }

  init(
    manifest: Manifest,
    modelsUrl: string,
    backend: BackendChoice,
    threads: number,
    wasmPaths?: string,
    download?: { readonly stallMs: number; readonly attempts?: number },
  ): void {
    const shared = this.latestId ? { latestId: this.latestId.buffer as SharedArrayBuffer } : {};
    const policy = download ? { download: { stallMs: download.stallMs, attempts: download.attempts ?? DOWNLOAD_ATTEMPTS } } : {};
    this.start({ type: 'init', manifest, modelsUrl, backend, threads, ...(wasmPaths ? { wasmPaths } : {}), ...shared, ...policy });
  }

  /**
   * After onLoadError: loads again what failed (files already verified come from Cache Storage).
   * When the worker or its runtime failed, a fresh worker starts from scratch instead.
   */
  retry(): void {
    if (!this.freshWorkerNeeded) return this.send({ type: 'retry' });
    this.freshWorkerNeeded = false;
    this.worker.onerror = null;
    this.worker.onmessage = null;
    this.worker.terminate();
    // Requests the old worker held are superseded: the page asks again once the models are ready.
    for (const id of [...this.waiting.keys()]) this.settle(id, (w) => w.resolve(null));
    this.worker = this.spawn();
    for (const message of this.started) this.send(message);
  }

  private start(message: WorkerRequest): void {
    this.started.push(message);
    this.send(message);
  }

  async generate(params: GenerateParams): Promise<GenerateResult | null> {
    const id = this.nextId++;
    const reply = await this.request(id, { type: 'generate', id, params });
    return reply?.type === 'result' ? reply : null;
  }

  /** A timeline's segments in one worker request; null when a newer request superseded it. */
  async generateTimeline(segments: readonly GenerateParams[]): Promise<TimelineResult | null> {
    const id = this.nextId++;
    const reply = await this.request(id, { type: 'timeline', id, segments });
    return reply?.type === 'timeline-result' ? reply : null;
  }

  /** The points of a sweep that ran to its end; null when it was superseded or stopped early. */
  async sweep(params: GenerateParams, nfes: readonly number[], repeats: number): Promise<readonly SweepPoint[] | null> {
    const outcome = await this.measure(params, nfes, repeats);
    return outcome && outcome.stopped === null ? outcome.points : null;
  }

  /** A sweep that may end early: null only when a newer request came before it started. */
  async measure(params: GenerateParams, nfes: readonly number[], repeats: number): Promise<SweepOutcome | null> {
    const id = this.nextId++;
    const reply = await this.request(id, { type: 'sweep', id, params, nfes, repeats });
    return reply?.type === 'sweep-result' ? { points: reply.points, stopped: reply.stopped ?? null } : null;
  }

  private request(id: number, message: WorkerRequest): Promise<WorkerResponse | null> {
    return new Promise((resolve, reject) => {
      this.waiting.set(id, { resolve, reject });
      // Mark older work stale before this request is even delivered.
      if (this.latestId) Atomics.store(this.latestId, 0, id);
      this.send(message);
    });
  }

  private send(message: WorkerRequest): void {
    this.worker.postMessage(message);
  }

  private receive(message: WorkerResponse): void {
    switch (message.type) {
      case 'progress':
        this.events.onProgress(message.file, message.loadedBytes, message.totalBytes);
        return;
      case 'file':
        this.events.onFileStage?.(message.file, message.stage, message.note);
        return;
      case 'ready':
        this.events.onReady(message.runtime, message.load);
        return;
      case 'error':
        if (message.id === undefined && message.faults?.some((f) => f.restart)) this.freshWorkerNeeded = true;
        if (message.id === undefined) this.events.onLoadError(message.message, message.faults ?? [{ message: message.message, ...(message.file ? { file: message.file } : {}) }]);
        else this.settle(message.id, (w) => w.reject(new WorkerError(message.message, message.file)));
        return;
      case 'superseded':
        this.settle(message.id, (w) => w.resolve(null));
        return;
      case 'result':
      case 'timeline-result':
      case 'sweep-result':
        this.settle(message.id, (w) => w.resolve(message));
        return;
    }
  }

  private settle(id: number, action: (waiter: Waiter) => void): void {
    const waiter = this.waiting.get(id);
    this.waiting.delete(id);
    if (waiter) action(waiter);
  }
}

/**
 * Why the worker's script did not start: a module worker that fails to load reports no reason,
 * so the script is fetched again to name its HTTP status, or the isolation header it lacks.
 */
export async function explainWorkerFailure(url: string): Promise<string> {
  const file = new URL(url).pathname.split('/').pop() ?? url;
  const what = "the inference worker's script";
  let response: Response;
  try {
    response = await fetch(url, { cache: 'no-store' });
  } catch (error) {
    return `${file}: ${what} could not be fetched from ${url} (${String(error)}): check the connection, then press Retry`;
  }
  await response.body?.cancel();
  if (response.status === 404) return `${file}: not found at ${url} (HTTP 404): ${what} is missing: deploy web/dist whole, then press Retry`;
  if (!response.ok) return `${file}: HTTP ${response.status} from ${url}: the server failed to send ${what}: fix the server, then press Retry`;
  if (globalThis.crossOriginIsolated === true && response.headers.get('Cross-Origin-Embedder-Policy') !== 'require-corp') {
    return `${file}: served without "Cross-Origin-Embedder-Policy: require-corp", which this cross-origin isolated page needs for its worker: serve every file with the page's headers, then press Retry`;
  }
  return `${file}: ${what} did not start (the browser gave no reason): press Retry, and if it persists reload the page`;
}
