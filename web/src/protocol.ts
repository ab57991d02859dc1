/**
 * Messages between the page (ui/, main.ts) and the inference worker (worker.ts).
 * Every request that produces work carries a generation id; the worker answers
 * each id exactly once: with a result, `superseded`, or an error.
 */
import type { Manifest } from './manifest';
import type { BackendChoice, RuntimeInfo } from './runtime/session';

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

export type WorkerRequest =
  | {
      readonly type: 'init';
      readonly manifest: Manifest;
      /** Absolute URL of the folder holding manifest.json and the model files. */
      readonly modelsUrl: string;
      readonly backend: BackendChoice;
      readonly threads: number;
      readonly wasmPaths?: string;
      /**
       * Int32 slot holding the newest generation id, written by the page before each
       * request (cross-origin isolated pages only), so the worker can drop stale work
       * between steps without yielding to its event loop.
       */
      readonly latestId?: SharedArrayBuffer;
    }
  | { readonly type: 'generate'; readonly id: number; readonly params: GenerateParams }
  | {
      readonly type: 'sweep';
      readonly id: number;
      readonly params: GenerateParams;
      readonly nfes: readonly number[];
      readonly repeats: number;
    };

export interface LoadReport {
  readonly totalMs: number;
  /** Importing onnxruntime-web and picking the backend. */
  readonly runtimeMs: number;
  /** Per file: from Cache Storage or not, fetch + sha256 time, and session creation time (the first one includes WASM start-up). */
  readonly files: readonly { readonly file: string; readonly fromCache: boolean; readonly fetchMs: number; readonly sessionMs: number }[];
}

export type WorkerResponse =
  | { readonly type: 'progress'; readonly file: string; readonly loadedBytes: number; readonly totalBytes: number }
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
    }
  | { readonly type: 'sweep-result'; readonly id: number; readonly prompt: string; readonly points: readonly SweepPoint[] }
  | { readonly type: 'superseded'; readonly id: number }
  | {
      readonly type: 'error';
      /** Absent for load failures, which concern no single request. */
      readonly id?: number;
      readonly message: string;
      /** The model file at fault, when there is one. */
      readonly file?: string;
    };
