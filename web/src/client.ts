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

export class MotionClient {
  private nextId = 1;
  private readonly waiting = new Map<number, Waiter>();
  /** Newest generation id, shared with the worker where SharedArrayBuffer exists. */
  private readonly latestId: Int32Array | null =
    globalThis.crossOriginIsolated === true && typeof SharedArrayBuffer !== 'undefined' ? new Int32Array(new SharedArrayBuffer(4)) : null;

  constructor(private readonly worker: Worker, private readonly events: ClientEvents) {
    worker.onmessage = (event: MessageEvent<WorkerResponse>) => this.receive(event.data);
    worker.onerror = (event) => {
      const message = `inference worker failed: ${event.message}`;
      events.onLoadError(message, [{ message }]);
    };
  }

  /**
   * Optional, before init(): starts onnxruntime's WASM start-up now, e.g. while the page
   * still fetches the manifest. init() must then pass the same settings.
   */
  startRuntime(backend: BackendChoice, threads: number, wasmPaths?: string): void {
    this.send({ type: 'runtime', backend, threads, ...(wasmPaths ? { wasmPaths } : {}) });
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
    this.send({ type: 'init', manifest, modelsUrl, backend, threads, ...(wasmPaths ? { wasmPaths } : {}), ...shared, ...policy });
  }

  /** After onLoadError: loads again what failed (files already verified come from Cache Storage). */
  retry(): void {
    this.send({ type: 'retry' });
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
