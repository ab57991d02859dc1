/**
 * Inference worker: loads the models named in the manifest, then answers
 * generate/sweep requests. Only the newest request runs to completion: a
 * request that arrives mid-run makes the running one stop at its next step.
 */
/// <reference lib="webworker" />
import { AssetError, loadAsset, openModelCache, type LoadedAsset } from './assets';
import type { Manifest, ModelEntry, ModelKey } from './manifest';
import { createLatestOnlyQueue, type LatestOnlyQueue } from './latestOnly';
import { encodeText, generateMotion, type LoadedModels, type PipelineContext, type TextCondition } from './pipeline';
import type { GenerateParams, LoadReport, RuntimeRequest, StageTimings, SweepPoint, WorkerRequest, WorkerResponse } from './protocol';
import { initRuntime, type ModelSession, type Runtime } from './runtime/session';
import { startSessionHelper, type SessionHelper } from './sessionHelper';
import { PromptTokenizer } from './tokenizer';

declare const self: DedicatedWorkerGlobalScope;

type Job = Extract<WorkerRequest, { id: number }>;

interface Loaded {
  readonly manifest: Manifest;
  readonly tokenizer: PromptTokenizer;
  readonly models: LoadedModels;
}

let loading: Promise<Loaded> | null = null;
/** The last prompt's encoding; sliders other than the prompt reuse it. */
let textCache: TextCondition | null = null;

const post = (message: WorkerResponse, transfer: Transferable[] = []): void => self.postMessage(message, transfer);

/** Built at "init", when it is known whether the page shares the newest generation id. */
let queue: LatestOnlyQueue<Job> | null = null;

function createQueue(latestId: Int32Array | null): LatestOnlyQueue<Job> {
  return createLatestOnlyQueue<Job>(
    async (job, checkpoint) => {
      if (!loading) throw new Error('the worker got a request before "init"');
      const loaded = await loading.catch(() => {
        throw new Error('the models failed to load (see the message above); fix the file and reload the page');
      });
      const ctx: PipelineContext = { ...loaded, checkpoint };
      if (job.type === 'generate') await runGenerate(ctx, job.id, job.params);
      else post({ type: 'sweep-result', id: job.id, prompt: job.params.prompt, points: await runSweep(ctx, job.params, job.nfes, job.repeats) });
    },
    (job) => post({ type: 'superseded', id: job.id }),
    (job, error) => post(errorResponse(error, job.id)),
    latestId ? (job) => Atomics.load(latestId, 0) !== job.id : undefined,
  );
}

self.onmessage = (event: MessageEvent<WorkerRequest>) => {
  const request = event.data;
  if (request.type === 'runtime') {
    startRuntime(request).catch(() => undefined); // reported by "init", which awaits it
    return;
  }
  if (request.type === 'init') {
    queue = createQueue(request.latestId ? new Int32Array(request.latestId) : null);
    loading = load(request);
    loading.catch((error: unknown) => post(errorResponse(error)));
    return;
  }
  if (!queue) return post(errorResponse(new Error('the worker got a request before "init"'), request.id));
  queue.submit(request);
};

async function runGenerate(ctx: PipelineContext, id: number, params: GenerateParams): Promise<void> {
  const motion = await generateMotion(ctx, params, textCache);
  textCache = motion.condition;
  post(
    {
      type: 'result',
      id,
      joints: motion.joints,
      frames: motion.frames,
      fps: motion.fps,
      params,
      unconditional: motion.condition.unconditional,
      tokenCount: motion.condition.tokenCount,
      droppedTokens: motion.condition.droppedTokens,
      timings: motion.timings,
    },
    [motion.joints.buffer],
  );
}

/** Times full generations (text encoding included, never cached) at each NFE; reports medians. */
async function runSweep(ctx: PipelineContext, params: GenerateParams, nfes: readonly number[], repeats: number): Promise<SweepPoint[]> {
  const points: SweepPoint[] = [];
  for (const nfe of nfes) {
    const runs: StageTimings[] = [];
    for (let r = 0; r < repeats; r++) runs.push((await generateMotion(ctx, { ...params, nfe }, null)).timings);
    points.push({ nfe, timings: medianTimings(runs) });
  }
  // Leave the cache holding this prompt so the next slider move stays fast.
  textCache = await encodeText(ctx, params.prompt);
  return points;
}

function median(values: readonly number[]): number {
  const sorted = [...values].sort((a, b) => a - b);
  const mid = sorted.length >> 1;
  return sorted.length % 2 ? (sorted[mid] as number) : ((sorted[mid - 1] as number) + (sorted[mid] as number)) / 2;
}

function medianTimings(runs: readonly StageTimings[]): StageTimings {
  const first = runs[0];
  if (!first) throw new Error('sweep needs at least one repeat');
  return {
    textCached: false,
    encodeMs: median(runs.map((r) => r.encodeMs)),
    clusterMs: median(runs.map((r) => r.clusterMs)),
    stepsMs: first.stepsMs.map((_, k) => median(runs.map((r) => r.stepsMs[k] ?? 0))),
    decodeMs: median(runs.map((r) => r.decodeMs)),
    totalMs: median(runs.map((r) => r.totalMs)),
  };
}

/** Session build order among the files already verified: the text encoder first, as a first generation needs it first. */
const SESSION_KEYS: readonly [ModelKey, keyof LoadedModels][] = [
  ['text_encoder', 'textEncoder'],
  ['cluster', 'cluster'],
  ['denoiser', 'denoiser'],
  ['decoder', 'decoder'],
];

/**
 * Built in the session helper worker (sessionHelper.ts) when there is one: the text encoder's
 * build is the longest, so it overlaps the other three on the second core.
 */
const HELPER_KEYS: ReadonlySet<ModelKey> = new Set<ModelKey>(['text_encoder']);

/**
 * The helper only pays when a core is left beside ORT's own threads. Measured on 2 cores
 * (fresh pages, interleaved, under training load): 1 thread + helper reached first motion a
 * median 281 ms sooner (26 pairs, faster in 18); 2 threads + helper was 526 ms later (6 pairs).
 */
function wantHelper(threads: number): boolean {
  return threads < (globalThis.navigator?.hardwareConcurrency || 1);
}

/** performance.now() at the worker's first request: the load report's zero. */
let loadStart: number | null = null;
let runtimeStarted: {
  readonly key: string;
  readonly ready: Promise<{ runtime: Runtime; runtimeMs: number }>;
  readonly helper: SessionHelper | null;
} | null = null;

/** Starts ORT once, and the session helper's ORT beside it; a later request must ask for the same settings (ORT's settings are global). */
function startRuntime(request: RuntimeRequest): Promise<{ runtime: Runtime; runtimeMs: number }> {
  const key = JSON.stringify([request.backend, request.threads, request.wasmPaths ?? null]);
  if (runtimeStarted) {
    if (runtimeStarted.key !== key) return Promise.reject(new Error(`"init" asks for runtime ${key}, but ${runtimeStarted.key} was started`));
    return runtimeStarted.ready;
  }
  const t0 = performance.now();
  loadStart ??= t0;
  const options = { backend: request.backend, threads: request.threads, ...(request.wasmPaths ? { wasmPaths: request.wasmPaths } : {}) };
  const ready = initRuntime(options).then((runtime) => ({ runtime, runtimeMs: performance.now() - t0 }));
  // Started now so that its ORT start-up, too, overlaps the downloads.
  runtimeStarted = { key, ready, helper: wantHelper(request.threads) ? startSessionHelper(options) : null };
  return ready;
}

interface Fetched {
  readonly field: keyof LoadedModels;
  readonly spec: ModelEntry;
  readonly asset: LoadedAsset;
  readonly fetchMs: number;
}

type FileReport = LoadReport['files'][number];

async function load(request: Extract<WorkerRequest, { type: 'init' }>): Promise<Loaded> {
  loadStart ??= performance.now();
  const { manifest, modelsUrl } = request;
  // Runtime (possibly started already by a "runtime" request), tokenizer and all model downloads overlap.
  const runtimeReady = startRuntime(request);
  const helper = runtimeStarted?.helper ?? null;
  const tokenizerReady = loadTokenizer(manifest, modelsUrl);
  const cacheReady = openModelCache();
  const onProgress = throttledProgress();
  const fetchHere = async (i: number): Promise<Fetched> => {
    const [key, field] = SESSION_KEYS[i] as [ModelKey, keyof LoadedModels];
    const t0 = performance.now();
    const spec = manifest.models[key];
    const asset = await loadAsset(modelsUrl, spec, await cacheReady, onProgress);
    return { field, spec, asset, fetchMs: performance.now() - t0 };
  };
  const models: Partial<Record<keyof LoadedModels, ModelSession>> = {};
  // In the order the sessions became ready.
  const files: FileReport[] = [];
  let fallback: string | null = null;
  // The helper's models: downloaded, verified and built there. Each resolves to true when
  // built, false when the helper failed for a reason other than a bad file (then done here).
  const remote = helper ? [...SESSION_KEYS.keys()].filter((i) => HELPER_KEYS.has((SESSION_KEYS[i] as [ModelKey, keyof LoadedModels])[0])) : [];
  const remoteBuilds = remote.map(async (i): Promise<boolean> => {
    const [key, field] = SESSION_KEYS[i] as [ModelKey, keyof LoadedModels];
    const spec = manifest.models[key];
    try {
      const s = await (helper as SessionHelper).runtime.loadSession(modelsUrl, spec, batchOfOne(spec), onProgress);
      models[field] = s;
      files.push({ file: spec.file, fromCache: s.fromCache, fetchMs: s.fetchMs, hashMs: s.hashMs, sessionMs: s.sessionMs, builtIn: 'session helper' });
      return true;
    } catch (error) {
      if (error instanceof AssetError) throw error; // the file is bad: the same error as if fetched here
      fallback ??= error instanceof Error ? error.message : String(error);
      return false;
    }
  });
  const local = [...SESSION_KEYS.keys()].filter((i) => !remote.includes(i));
  const downloads = new Map(local.map((i) => [i, fetchHere(i)]));
  for (const p of [runtimeReady, tokenizerReady, ...downloads.values(), ...remoteBuilds]) p.catch(() => undefined);
  const { runtime, runtimeMs } = await runtimeReady;
  const buildHere = async (f: Fetched): Promise<void> => {
    const t0 = performance.now();
    models[f.field] = await runtime.createSession(f.spec.file, f.asset.bytes, batchOfOne(f.spec));
    files.push({ file: f.spec.file, fromCache: f.asset.fromCache, fetchMs: f.fetchMs, hashMs: f.asset.hashMs, sessionMs: performance.now() - t0, builtIn: 'inference worker' });
  };
  // Building a session blocks this thread (ORT parses and optimises the graph synchronously),
  // so the ones built here are built one at a time, each as soon as its file is verified: of
  // the files ready, the first in SESSION_KEYS order, else whichever arrives next.
  const buildLocal = async (): Promise<void> => {
    const verified = new Map<number, Fetched>();
    downloads.forEach((p, i) => void p.then((f) => verified.set(i, f), () => undefined));
    const left = new Set(downloads.keys());
    while (left.size > 0) {
      const next = [...left].find((i) => verified.has(i));
      if (next === undefined) {
        // Resolves after the .then above has filled `verified` (callbacks run in order); rejects on a bad file.
        await Promise.race([...left].map((i) => downloads.get(i)));
        continue;
      }
      left.delete(next);
      await buildHere(verified.get(next) as Fetched);
    }
  };
  // A bad file on either side rejects at once, as before.
  const [, ...built] = await Promise.all([buildLocal(), ...remoteBuilds]);
  // Fallback: what the helper could not build is fetched and built here, one at a time.
  for (const [k, i] of remote.entries()) if (!built[k]) await buildHere(await fetchHere(i));
  if (helper && fallback !== null) helper.terminate();
  const tokenizer = await tokenizerReady;
  const helperRuntimeMs = helper ? await helper.runtime.ready.then((r) => r.runtimeMs, () => null) : null;
  const loadReport: LoadReport = {
    totalMs: performance.now() - loadStart,
    runtimeMs,
    files,
    helper: helper ? { runtimeMs: helperRuntimeMs, fallback } : null,
  };
  post({ type: 'ready', runtime: runtime.info, load: loadReport });
  return { manifest, tokenizer, models: models as LoadedModels };
}

/** The pipeline feeds one sequence at a time: every input's leading symbolic dimension (manifest: "batch") is 1. */
function batchOfOne(spec: ModelEntry): Record<string, number> {
  const fixed: Record<string, number> = {};
  for (const input of spec.inputs) {
    const lead = input.shape[0];
    if (typeof lead === 'string') fixed[lead] = 1;
  }
  return fixed;
}

/** Progress at most every 2 % of a file (and at its end): the page only shows a percentage. */
function throttledProgress(): (file: string, loadedBytes: number, totalBytes: number) => void {
  const lastSent = new Map<string, number>();
  return (file, loadedBytes, totalBytes) => {
    const last = lastSent.get(file) ?? 0;
    if (loadedBytes < totalBytes && loadedBytes - last < totalBytes / 50) return;
    lastSent.set(file, loadedBytes);
    post({ type: 'progress', file, loadedBytes, totalBytes });
  };
}

async function loadTokenizer(manifest: Manifest, modelsUrl: string): Promise<PromptTokenizer> {
  const fetchJson = async (file: string): Promise<object> => {
    const url = new URL(file, modelsUrl);
    const response = await fetch(url, { cache: 'no-cache' }).catch((error: unknown) => {
      throw new AssetError(file, 'network', `could not be fetched from ${url.href} (${String(error)})`);
    });
    if (!response.ok) throw new AssetError(file, response.status === 404 ? 'missing' : 'network', `HTTP ${response.status} from ${url.href}`);
    try {
      return (await response.json()) as object;
    } catch {
      throw new AssetError(file, 'truncated', 'is not valid JSON (truncated or corrupted download?)');
    }
  };
  const [json, config] = await Promise.all([fetchJson(manifest.text.tokenizer), fetchJson(manifest.text.tokenizer_config)]);
  return new PromptTokenizer(json, config, manifest.text.max_tokens);
}

function errorResponse(error: unknown, id?: number): WorkerResponse {
  const message = error instanceof Error ? error.message : String(error);
  const file = error instanceof AssetError ? error.file : undefined;
  return { type: 'error', message, ...(id !== undefined ? { id } : {}), ...(file !== undefined ? { file } : {}) };
}
