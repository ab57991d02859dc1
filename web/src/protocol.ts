/**
 * Messages between the page (ui/, main.ts) and the inference worker (worker.ts).
 * Every request that produces work carries a generation id; the worker answers
 * each id exactly once: with a result, `superseded`, or an error.
 */
import type { Manifest } from './manifest';
import type { BackendChoice, RuntimeInfo } from './runtime/session';
import type { UnderstoodAs } from './text/understanding';

export interface GenerateParams {
  /** Raw prompt; empty or blank means unconditional motion. */
  readonly prompt: string;
  /** Denoiser evaluations, manifest.controls.nfe range. */
  readonly nfe: number;
  /** Guidance scale fed to the denoiser, manifest.controls.omega range. */
  readonly omega: number;
  /** Motion length in seconds, manifest.controls.seconds range. */
  readonly seconds: number;
  /** uint32 noise seed. */
  readonly seed: number;
}

/** Milliseconds spent inside the worker for one generation. */
export interface StageTimings {
  /** True when the prompt's embedding came from the worker's one-entry cache. */
  readonly textCached: boolean;
  /** True when the embedding came from the manifest's precomputed table (textEmbeddings.ts); encodeMs is then 0. */
  readonly textPrecomputed?: boolean;
  readonly encodeMs: number;
  readonly clusterMs: number;
  /** One entry per denoiser call, in order. */
  readonly stepsMs: readonly number[];
  readonly decodeMs: number;
  /** From request start to joints ready, including tokenising and noise. */
  readonly totalMs: number;
}

export interface SweepPoint {
  readonly nfe: number;
  /** Median over the repeats of each stage, text encoding always included. */
  readonly timings: StageTimings;
}

/** Where and how onnxruntime-web runs; known from the page URL before the manifest arrives. */
export interface RuntimeRequest {
  readonly backend: BackendChoice;
  readonly threads: number;
  readonly wasmPaths?: string;
}

export type WorkerRequest =
  /**
   * Optional, before "init": starts ORT's WASM start-up (download, compile, thread pool)
   * while the page still fetches the manifest. "init" with the same settings reuses it.
   */
  | ({ readonly type: 'runtime' } & RuntimeRequest)
  | ({
      readonly type: 'init';
      readonly manifest: Manifest;
      /** Absolute URL of the folder holding manifest.json and the model files. */
      readonly modelsUrl: string;
      /**
       * Int32 slot holding the newest generation id, written by the page before each
       * request (cross-origin isolated pages only), so the worker can drop stale work
       * between steps without yielding to its event loop.
       */
      readonly latestId?: SharedArrayBuffer;
      /** Stall timeout and tries per model download (assets.ts DEFAULT_POLICY when absent). */
      readonly download?: { readonly stallMs: number; readonly attempts: number };
    } & RuntimeRequest)
  /** After a failed load: loads again what failed; sessions already built are kept, verified files come from Cache Storage. */
  | { readonly type: 'retry' }
  | { readonly type: 'generate'; readonly id: number; readonly params: GenerateParams }
  /** A timeline's segments, generated one after the other in one request (no round trip between them). */
  | { readonly type: 'timeline'; readonly id: number; readonly segments: readonly GenerateParams[] }
  | {
      readonly type: 'sweep';
      readonly id: number;
      readonly params: GenerateParams;
      readonly nfes: readonly number[];
      readonly repeats: number;
    };

/**
 * Worker-side load times, ms. Downloads, hashing and ORT's start-up overlap, so the parts
 * do not add up to the total.
 */
export interface LoadReport {
  /** From the worker's first request ("runtime" or "init") to every session built. */
  readonly totalMs: number;
  /** ORT start-up: import, WASM download and compile, thread pool, a one-node session. */
  readonly runtimeMs: number;
  /**
   * Per file, in the order its session became ready: from Cache Storage or not; fetch + size
   * and sha256 check (hashMs: the sha256 alone); session creation (the wait for the runtime
   * and for the session before it not included); the worker that built it.
   */
  readonly files: readonly {
    readonly file: string;
    readonly fromCache: boolean;
    readonly fetchMs: number;
    readonly hashMs: number;
    readonly sessionMs: number;
    /** "session helper": built in parallel in the helper worker, which also runs it. */
    readonly builtIn: 'inference worker' | 'session helper';
  }[];
  /**
   * The session helper worker, null where none could be started (every session then built
   * in the inference worker). runtimeMs: its ORT start-up, null if that failed; fallback:
   * why the inference worker had to build the helper's sessions itself, null if it did not.
   */
  readonly helper: { readonly runtimeMs: number | null; readonly fallback: string | null } | null;
  /**
   * Load events in the order they happened, each at performance.timeOrigin + performance.now()
   * of the worker (ms since the epoch), so the page can place them on its own clock.
   */
  readonly events?: readonly { readonly event: string; readonly at: number }[];
}

/**
 * A model file's step while loading: cached (from Cache Storage), retrying (a download try
 * failed), checking (sha256), building (ORT session), ready.
 */
export type FileStage = 'cached' | 'retrying' | 'checking' | 'building' | 'ready';

export type WorkerResponse =
  | { readonly type: 'progress'; readonly file: string; readonly loadedBytes: number; readonly totalBytes: number }
  | { readonly type: 'file'; readonly file: string; readonly stage: FileStage; readonly note?: string }
  | { readonly type: 'ready'; readonly runtime: RuntimeInfo; readonly load: LoadReport }
  | {
      readonly type: 'result';
      readonly id: number;
      /** (frames, 22, 3) metres, flat; transferred, not copied. */
      readonly joints: Float32Array;
      readonly frames: number;
      readonly fps: number;
      readonly params: GenerateParams;
      readonly unconditional: boolean;
      readonly tokenCount: number;
      readonly droppedTokens: number;
      readonly timings: StageTimings;
      /** What the label table made of the prompt's embedding (its anchor drove the motion); null: empty prompt or no table. */
      readonly understood: UnderstoodAs | null;
    }
  | {
      readonly type: 'timeline-result';
      readonly id: number;
      /** Per segment, in order: (frames, 22, 3) metres, flat; transferred, not copied. */
      readonly parts: readonly { readonly joints: Float32Array; readonly frames: number }[];
      /** Per segment: the worker's timings (text encoding included unless cached or precomputed). */
      readonly timings: readonly StageTimings[];
      /** The most word pieces any segment's prompt lost to truncation. */
      readonly droppedTokens: number;
      /** The whole request inside the worker. */
      readonly totalMs: number;
    }
  | {
      readonly type: 'sweep-result';
      readonly id: number;
      readonly prompt: string;
      readonly points: readonly SweepPoint[];
      /** Why the sweep ended before its last NFE (points then holds the NFEs measured); absent when complete. */
      readonly stopped?: string;
    }
  | { readonly type: 'superseded'; readonly id: number }
  | {
      readonly type: 'error';
      /** Absent for load failures, which concern no single request. */
      readonly id?: number;
      readonly message: string;
      /** The model file at fault, when there is one. */
      readonly file?: string;
      /** Load failures: every file at fault, each with its own message, found in the same load. */
      readonly faults?: readonly LoadFault[];
    };

export interface LoadFault {
  /** The file at fault; absent for a failure tied to no file. */
  readonly file?: string;
  readonly message: string;
  /**
   * Retry needs a fresh worker: the worker itself or onnxruntime failed to start (a failed module
   * import stays failed in the worker that made it, and onnxruntime keeps its failed start).
   */
  readonly restart?: boolean;
}
