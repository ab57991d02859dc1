/**
 * Inference worker: loads the models named in the manifest, then answers
 * generate/sweep requests. Only the newest request runs to completion: a
 * request that arrives mid-run makes the running one stop at its next step.
 */
/// <reference lib="webworker" />
import { AssetError, cacheKey, DEFAULT_POLICY, loadAsset, openModelCache, pruneModelCaches, type LoadedAsset } from './assets';
import { MODEL_KEYS, type Manifest, type ModelEntry, type ModelKey } from './manifest';
import { createLatestOnlyQueue, SupersededError, type LatestOnlyQueue } from './latestOnly';
import { encodeText, encodeTexts, generateMotion, hasPrecomputed, type LoadedModels, type PipelineContext, type TextCondition } from './pipeline';
import type { FileStage, GenerateParams, LoadFault, LoadReport, RuntimeRequest, StageTimings, SweepPoint, WorkerRequest, WorkerResponse } from './protocol';
import { isBlankPrompt } from './prompt';
import { buildModelSession, fixedDimensionsOf } from './runtime/modelSession';
import { initRuntime, type ModelSession, type Runtime, type RuntimeOptions } from './runtime/session';
import { startSessionHelper, type SessionHelper } from './sessionHelper';
import { precomputedTexts, type PrecomputedText } from './textEmbeddings';
import { PromptTokenizer } from './tokenizer';
import { labelTableOf, understoodAs } from './text/understanding';

declare const self: DedicatedWorkerGlobalScope;

type Job = Extract<WorkerRequest, { id: number }>;

interface Loaded {
  readonly manifest: Manifest;
  readonly tokenizer: PromptTokenizer | null;
  readonly models: LoadedModels;
  readonly precomputed: ReadonlyMap<string, PrecomputedText>;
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
      // A prompt with a precomputed embedding starts once the three models after the text
      // encoder are built: the page's first motion does not wait for the encoder.
      const early = job.type === 'generate' && lastInit !== null && hasPrecomputed({ manifest: lastInit.manifest, precomputed: precomputedOf(lastInit.manifest) }, job.params.prompt);
      // Counted from now when early, so the encoder's build waits for it (buildLocal); a request
      // that needs the encoder is counted only once it runs, as it waits for that build.
      let counted = early;
      if (counted) jobsRunning++;
      try {
        const loaded = await (early ? Promise.race([core.ready, loading]) : loading).catch(() => {
          throw new Error('the models failed to load (see the message above): fix what it names, then press Retry');
        });
        const ctx: PipelineContext = { ...loaded, checkpoint };
        if (!counted) jobsRunning++;
        counted = true;
        if (job.type === 'generate') await runGenerate(ctx, job.id, job.params);
        else if (job.type === 'timeline') await runTimeline(ctx, job.id, job.segments);
        else post({ type: 'sweep-result', id: job.id, prompt: job.params.prompt, ...(await runSweep(ctx, job.params, job.nfes, job.repeats)) });
      } finally {
        if (counted && --jobsRunning === 0) for (const wake of idleWaiters.splice(0)) wake();
      }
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
    lastInit = request;
    startLoad(request);
    // The label table's rows decoded while the models download, not on the first generation.
    setTimeout(() => {
      try {
        labelTableOf(request.manifest.understanding, request.manifest.text.embedding_dim);
      } catch {
        // the page's validation refuses a damaged table; a generation would name it again
      }
    }, 0);
    return;
  }
  if (request.type === 'retry') {
    // "Models ready in …" then counts from this Retry, not from the first try.
    if (lastInit && loadFailed) {
      loadStart = performance.now();
      startLoad(lastInit);
    }
    return;
  }
  if (!queue) return post(errorResponse(new Error('the worker got a request before "init"'), request.id));
  queue.submit(request);
};

let loadFailed = false;
let jobsRunning = 0;
const idleWaiters: (() => void)[] = [];
/** Resolves at once when no request runs, else when the running ones are done. */
const whenIdle = (): Promise<void> => (jobsRunning === 0 ? Promise.resolve() : new Promise((resolve) => idleWaiters.push(resolve)));

let precomputedFor: { manifest: Manifest; table: ReadonlyMap<string, PrecomputedText> } | null = null;
function precomputedOf(manifest: Manifest): ReadonlyMap<string, PrecomputedText> {
  if (precomputedFor?.manifest !== manifest) precomputedFor = { manifest, table: precomputedTexts(manifest.text_embeddings) };
  return precomputedFor.table;
}

/** The models a prompt with a precomputed embedding needs; `ready` resolves once they are built. */
const CORE_KEYS: readonly ModelKey[] = ['cluster', 'denoiser', 'decoder'];
const core = ((): { ready: Promise<Loaded>; check(manifest: Manifest): void } => {
  let resolve: (loaded: Loaded) => void = () => undefined;
  let done = false;
  const ready = new Promise<Loaded>((r) => (resolve = r));
  return {
    ready,
    check(manifest) {
      if (done || !CORE_KEYS.every((key) => built.has(key))) return;
      done = true;
      const session = (key: ModelKey) => (built.get(key) as { session: ModelSession }).session;
      // Only reached for table prompts, which never call the encoder; it is there once `loading` is.
      const textEncoder: ModelSession = built.get('text_encoder')?.session ?? {
        inputNames: [],
        outputNames: [],
        run: async (feeds) => (await (loading as Promise<Loaded>)).models.textEncoder.run(feeds),
        release: async () => undefined,
      };
      loadEvent('core models ready');
      resolve({
        manifest,
        tokenizer: tokenizerLoaded,
        models: { textEncoder, cluster: session('cluster'), denoiser: session('denoiser'), decoder: session('decoder') },
        precomputed: precomputedOf(manifest),
      });
    },
  };
})();

function startLoad(request: InitRequest): void {
  loadFailed = false;
  loading = load(request);
  loading.catch((error: unknown) => {
    loadFailed = true;
    post(errorResponse(error));
  });
}

/** A prompt the text encoder cannot read anything in (see prompt.ts) runs as the unconditional one. */
function effective(params: GenerateParams): GenerateParams {
  return isBlankPrompt(params.prompt) ? { ...params, prompt: '' } : params;
}

async function runGenerate(ctx: PipelineContext, id: number, params: GenerateParams): Promise<void> {
  const motion = await generateMotion(ctx, effective(params), textCache);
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
      understood: motion.condition.understanding ? understoodAs(motion.condition.understanding) : null,
    },
    [motion.joints.buffer],
  );
}

/**
 * A timeline's segments back to back in this one request: no message, page work or drawing
 * between them. A prompt used by several segments is encoded once.
 *
 * Every prompt's encoding is asked for before the first segment samples, in the text-encoder
 * calls textBatches() groups them into (pipeline.ts encodeTexts). With the session helper (sessionHelper.ts) the
 * text encoder runs on the other core, so the next batch's encoding overlaps the sampling and
 * decoding here instead of following it. A segment's totalMs is its share of the request's wall
 * time (from the previous segment's end to its own), so the segments add up to the worker's
 * total; encodeMs is its share of its batch's encoder call.
 */
async function runTimeline(ctx: PipelineContext, id: number, segments: readonly GenerateParams[]): Promise<void> {
  const start = performance.now();
  const parts: { joints: Float32Array; frames: number }[] = [];
  const timings: StageTimings[] = [];
  const wanted = segments.map(effective);
  const encodings = new Map<string, Promise<TextCondition>>();
  // The last prompt's encoding, when it came the way generateMotion would get it (table or encoder).
  const cached = textCache && textCache.precomputed === hasPrecomputed(ctx, textCache.prompt) ? textCache : null;
  if (cached) encodings.set(cached.prompt, Promise.resolve(cached));
  const fresh = [...new Set(wanted.map((p) => p.prompt.trim()))].filter((prompt) => !encodings.has(prompt));
  for (const prompts of textBatches(fresh)) {
    const conditions = encodeTexts(ctx, prompts);
    prompts.forEach((prompt, k) => encodings.set(prompt, conditions.then((c) => c[k] as TextCondition)));
  }
  // Each is awaited in order below, where a failure (or a newer request) ends the timeline.
  for (const encoding of encodings.values()) encoding.catch(() => undefined);
  let droppedTokens = 0;
  let segmentStart = start;
  for (const params of wanted) {
    const condition = await (encodings.get(params.prompt.trim()) as Promise<TextCondition>);
    const motion = await generateMotion(ctx, params, condition);
    textCache = motion.condition;
    parts.push({ joints: motion.joints, frames: motion.frames });
    const end = performance.now();
    const fromCache = condition === cached;
    timings.push({
      ...motion.timings,
      textCached: fromCache,
      encodeMs: fromCache ? 0 : condition.encodeMs,
      clusterMs: fromCache ? 0 : condition.clusterMs,
      totalMs: end - segmentStart,
    });
    segmentStart = end;
    droppedTokens = Math.max(droppedTokens, motion.condition.droppedTokens);
  }
  post({ type: 'timeline-result', id, parts, timings, droppedTokens, totalMs: performance.now() - start }, parts.map((p) => p.joints.buffer as ArrayBuffer));
}

/**
 * A timeline's prompts grouped into text-encoder calls. With the encoder in the session helper:
 * the first alone, so the first segment starts as soon as possible, then pairs, which cost 1.2
 * single calls (37 against 31 ms, onnxruntime-web WASM, 1 thread) and are ready before the
 * segments here need them. Without the helper everything runs on this thread: one call for all
 * (six cost 99 ms against 186 one by one).
 */
function textBatches(prompts: readonly string[]): string[][] {
  if (built.get('text_encoder')?.report.builtIn !== 'session helper') return prompts.length > 0 ? [[...prompts]] : [];
  const batches = prompts.slice(0, 1).map((p) => [p]);
  for (let i = 1; i < prompts.length; i += 2) batches.push(prompts.slice(i, i + 2));
  return batches;
}

/**
 * Times full generations (text encoding included, never cached) at each NFE; reports medians.
 * A newer request (a slider moved) ends it early: the NFEs measured so far come back with
 * the reason, so the page can say why the chart is partial.
 */
async function runSweep(
  ctx: PipelineContext,
  requested: GenerateParams,
  nfes: readonly number[],
  repeats: number,
): Promise<{ points: SweepPoint[]; stopped?: string }> {
  const params = effective(requested);
  const points: SweepPoint[] = [];
  try {
    for (const nfe of nfes) {
      const runs: StageTimings[] = [];
      // The encoder runs even for a prompt in the manifest's table: the sweep times the whole pipeline.
      for (let r = 0; r < repeats; r++) runs.push((await generateMotion(ctx, { ...params, nfe }, null, false)).timings);
      points.push({ nfe, timings: medianTimings(runs) });
    }
  } catch (error) {
    if (!(error instanceof SupersededError)) throw error;
    return { points, stopped: `a newer request (a control changed) stopped it after ${points.length} of ${nfes.length} NFE values` };
  }
  // Leave the cache holding this prompt so the next slider move stays fast; a newer request may skip that.
  textCache = await encodeText(ctx, params.prompt).catch((error: unknown) => {
    if (error instanceof SupersededError) return textCache;
    throw error;
  });
  return { points };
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
const SESSION_KEYS: readonly (readonly [ModelKey, keyof LoadedModels])[] = [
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
  helper: SessionHelper | null;
  readonly options: RuntimeOptions;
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
  loadEvent('runtime start');
  const options = { backend: request.backend, threads: request.threads, ...(request.wasmPaths ? { wasmPaths: request.wasmPaths } : {}) };
  const ready = initRuntime(options).then(
    (runtime) => {
      loadEvent('runtime ready');
      return { runtime, runtimeMs: performance.now() - t0 };
    },
    (error: unknown) => {
      throw new RuntimeFailure(error);
    },
  );
  runtimeStarted = { key, ready, helper: null, options };
  return ready;
}

/**
 * The session helper (null where it does not pay or cannot start), started once, when the load
 * first needs the text encoder: its ORT start-up then overlaps that download.
 */
function startHelper(request: RuntimeRequest): SessionHelper | null {
  if (!runtimeStarted || !wantHelper(request.threads)) return null;
  if (!helperTried) {
    helperTried = true;
    runtimeStarted.helper = startSessionHelper(runtimeStarted.options);
  }
  return runtimeStarted.helper;
}
let helperTried = false;

interface Fetched {
  readonly spec: ModelEntry;
  readonly asset: LoadedAsset;
  /** The model's web form (runtime/webGraph.ts), when the manifest has one. */
  readonly webGraph: LoadedAsset | null;
  readonly fetchMs: number;
}

type FileReport = LoadReport['files'][number];
type InitRequest = Extract<WorkerRequest, { type: 'init' }>;

/** Every failure of one load, so the page can name all the bad files at once. */
class LoadFailure extends Error {
  constructor(readonly faults: readonly LoadFault[]) {
    super(faults.length === 1 ? (faults[0] as LoadFault).message : `${faults.length} problems stopped the models from loading`);
    this.name = 'LoadFailure';
  }
}

/** Sessions built so far, kept across a failed load so that a retry only does what failed. */
const built = new Map<ModelKey, { readonly field: keyof LoadedModels; readonly session: ModelSession; readonly report: FileReport }>();
/** Keys in the order their sessions became ready (the load report's order). */
const readyOrder: ModelKey[] = [];
let tokenizerLoaded: PromptTokenizer | null = null;
/** Why the session helper was given up; once set, every later load builds everything here. */
let helperFallback: string | null = null;
let lastInit: InitRequest | null = null;

/** The load report's events (protocol.ts LoadReport.events). */
const loadEvents: { event: string; at: number }[] = [];
function loadEvent(event: string): void {
  loadEvents.push({ event, at: performance.timeOrigin + performance.now() });
}

function fileStage(file: string, stage: FileStage, note?: string): void {
  if (stage === 'building' || stage === 'ready') loadEvent(`${file} ${stage}`);
  post({ type: 'file', file, stage, ...(note !== undefined ? { note } : {}) });
}

function markBuilt(key: ModelKey, field: keyof LoadedModels, session: ModelSession, report: FileReport): void {
  built.set(key, { field, session, report });
  readyOrder.push(key);
  fileStage(report.file, 'ready');
  if (lastInit) core.check(lastInit.manifest);
}

/** onnxruntime did not start in this worker; only a fresh worker can start it again (LoadFault.restart). */
class RuntimeFailure extends Error {
  constructor(readonly reason: unknown) {
    super(reason instanceof Error ? reason.message : String(reason));
    this.name = 'RuntimeFailure';
  }
}

function faultOf(error: unknown): LoadFault {
  if (error instanceof RuntimeFailure) return { ...faultOf(error.reason), restart: true };
  if (error instanceof LoadFailure) return error.faults[0] ?? { message: error.message };
  const message = error instanceof Error ? error.message : String(error);
  return error instanceof AssetError ? { file: error.file, message } : { message };
}

async function load(request: InitRequest): Promise<Loaded> {
  loadStart ??= performance.now();
  loadEvent('init');
  const { manifest, modelsUrl } = request;
  const policy = request.download ?? DEFAULT_POLICY;
  const faults: LoadFault[] = [];
  const fail = (error: unknown): void => {
    for (const fault of error instanceof LoadFailure ? error.faults : [faultOf(error)]) {
      if (!faults.some((f) => f.message === fault.message)) faults.push(fault);
    }
  };
  const runtimeReady = startRuntime(request);
  const cacheReady = openModelCache();
  const events = { onProgress: throttledProgress(), onStage: fileStage, policy };
  for (const key of readyOrder) fileStage((built.get(key) as { report: FileReport }).report.file, 'ready');
  const todo = SESSION_KEYS.filter(([key]) => !built.has(key));
  // With precomputed embeddings (textEmbeddings.ts) a first motion needs neither the tokenizer nor
  // the text encoder: the load runs in two phases, and the encoder's download, its build and the
  // session helper's ORT start-up wait until the other three models are built and the requests
  // that can run without the encoder are done, so none of them competes for the CPU with those.
  const deferEncoder = precomputedOf(manifest).size > 0;
  const phases = deferEncoder
    ? [todo.filter(([key]) => CORE_KEYS.includes(key)), todo.filter(([key]) => !CORE_KEYS.includes(key))]
    : [todo];
  let tokenizerReady: Promise<PromptTokenizer> | null = null;
  const startTokenizer = (): Promise<PromptTokenizer> => {
    if (!tokenizerReady) {
      tokenizerReady = tokenizerLoaded ? Promise.resolve(tokenizerLoaded) : loadTokenizer(manifest, modelsUrl);
      tokenizerReady.catch(() => undefined); // its failure is a fault of this load, collected below
    }
    return tokenizerReady;
  };
  if (!deferEncoder) startTokenizer();
  let helper: SessionHelper | null = null;
  for (const [phase, keys] of phases.entries()) {
    if (phase > 0) {
      // A runtime that did not start is this load's fault; any fault ends it here, so the
      // requests waiting for the first phase's models hear of it instead of waiting on.
      await runtimeReady.catch(fail);
      if (faults.length > 0) break;
      await whenIdle();
    }
    const needsEncoder = keys.some(([key]) => !CORE_KEYS.includes(key));
    if (needsEncoder) {
      startTokenizer();
      helper = helperFallback === null ? startHelper(request) : null;
    }
    await loadKeys(keys, { manifest, modelsUrl, runtimeReady, cacheReady, events, helper, fail });
  }
  const results = await Promise.allSettled([runtimeReady, startTokenizer()]);
  for (const r of results) if (r.status === 'rejected') fail(r.reason);
  const [, tokenizerResult] = results;
  if (tokenizerResult?.status === 'fulfilled') tokenizerLoaded = tokenizerResult.value as PromptTokenizer;
  if (faults.length === 0) {
    const { runtime, runtimeMs } = await runtimeReady;
    if (runtimeStarted?.helper && helperFallback !== null) runtimeStarted.helper.terminate();
    if (faults.length === 0) return finishLoad(manifest, modelsUrl, runtime, runtimeMs, helper !== null || helperFallback !== null);
  }
  throw new LoadFailure(faults);
}

interface LoadContext {
  readonly manifest: Manifest;
  readonly modelsUrl: string;
  readonly runtimeReady: Promise<{ runtime: Runtime; runtimeMs: number }>;
  readonly cacheReady: ReturnType<typeof openModelCache>;
  readonly events: { onProgress: ReturnType<typeof throttledProgress>; onStage: typeof fileStage; policy: NonNullable<InitRequest['download']> };
  readonly helper: SessionHelper | null;
  fail(error: unknown): void;
}

/**
 * Downloads, verifies and builds `keys`: the helper's (HELPER_KEYS) there, the others here;
 * a failure is handed to `fail` and the others carry on, so one load names every bad file.
 */
async function loadKeys(keys: readonly (readonly [ModelKey, keyof LoadedModels])[], c: LoadContext): Promise<void> {
  const { manifest, modelsUrl, events, helper, fail } = c;
  const fetchHere = async ([key]: readonly [ModelKey, keyof LoadedModels]): Promise<Fetched> => {
    const t0 = performance.now();
    const spec = manifest.models[key];
    const cache = await c.cacheReady;
    // Fetched for either backend (79-149 kB): which one runs is known only once ORT has started.
    const [asset, webGraph] = await Promise.allSettled([
      loadAsset(modelsUrl, spec, cache, events),
      spec.web_graph ? loadAsset(modelsUrl, spec.web_graph, cache, events) : null,
    ]);
    // Both files bad: both named, as for any two files of one load.
    const bad = [asset, webGraph].flatMap((r) => (r.status === 'rejected' ? [r.reason as unknown] : []));
    if (bad.length > 0) throw bad.length === 1 ? bad[0] : new LoadFailure(bad.map(faultOf));
    const value = <T>(r: PromiseSettledResult<T>): T => (r as PromiseFulfilledResult<T>).value;
    return { spec, asset: value(asset), webGraph: value(webGraph), fetchMs: performance.now() - t0 };
  };
  // The helper's models: downloaded, verified and built there. Each resolves to true when
  // built, false when the helper failed for a reason other than a bad file (then done here).
  const remote = helper ? keys.filter(([key]) => HELPER_KEYS.has(key)) : [];
  const remoteBuilds = remote.map(async ([key, field]): Promise<boolean> => {
    const spec = manifest.models[key];
    try {
      const s = await (helper as SessionHelper).runtime.loadSession(modelsUrl, spec, fixedDimensionsOf(key, spec), events);
      markBuilt(key, field, s, { file: spec.file, fromCache: s.fromCache, fetchMs: s.fetchMs, hashMs: s.hashMs, sessionMs: s.sessionMs, builtIn: 'session helper' });
      return true;
    } catch (error) {
      if (error instanceof AssetError) throw error; // the file is bad: the same error as if fetched here
      helperFallback ??= error instanceof Error ? error.message : String(error);
      return false;
    }
  });
  const local = keys.filter((k) => !remote.includes(k));
  const downloads = new Map(local.map((k) => [k, fetchHere(k)]));
  const buildHere = async (runtime: Runtime, [key, field]: readonly [ModelKey, keyof LoadedModels], f: Fetched): Promise<void> => {
    fileStage(f.spec.file, 'building');
    const t0 = performance.now();
    try {
      const session = await buildModelSession(runtime, key, f.spec, f.asset.bytes, f.webGraph?.bytes ?? null);
      markBuilt(key, field, session, { file: f.spec.file, fromCache: f.asset.fromCache, fetchMs: f.fetchMs, hashMs: f.asset.hashMs, sessionMs: performance.now() - t0, builtIn: 'inference worker' });
    } catch (error) {
      // Bytes that passed their check but that onnxruntime cannot read: the model's row is at fault.
      fail(error instanceof AssetError || error instanceof LoadFailure ? error : new LoadFailure([{ file: f.spec.file, message: error instanceof Error ? error.message : String(error) }]));
    }
  };
  // Building a session blocks this thread (ORT parses and optimises the graph synchronously),
  // so the ones built here are built one at a time, each as soon as its file is verified: of
  // the files ready, the first in SESSION_KEYS order, else whichever arrives next.
  const buildLocal = async (runtime: Runtime): Promise<void> => {
    const waiting: [readonly [ModelKey, keyof LoadedModels], Fetched][] = [];
    let downloading = downloads.size;
    let wake: (() => void) | null = null;
    for (const [k, p] of downloads) {
      void p.then((f) => void waiting.push([k, f]), () => undefined).finally(() => {
        downloading--;
        wake?.();
      });
    }
    while (downloading > 0 || waiting.length > 0) {
      if (waiting.length === 0) {
        await new Promise<void>((resolve) => (wake = resolve));
        continue;
      }
      waiting.sort(([a], [b]) => SESSION_KEYS.indexOf(a) - SESSION_KEYS.indexOf(b));
      const [k, f] = waiting.shift() as [readonly [ModelKey, keyof LoadedModels], Fetched];
      await buildHere(runtime, k, f);
    }
  };
  const localBuilds = c.runtimeReady.then(({ runtime }) => buildLocal(runtime), () => undefined);
  const results = await Promise.allSettled([...downloads.values(), ...remoteBuilds, localBuilds]);
  for (const r of results) if (r.status === 'rejected') fail(r.reason);
  // Fallback: what the helper could not build because it broke (not because the file was bad:
  // that is a fault already) is fetched and built here, one at a time.
  const rt = await c.runtimeReady.catch(() => null);
  if (!rt) return;
  const remoteResults = await Promise.allSettled(remoteBuilds);
  for (const [i, k] of remote.entries()) {
    const r = remoteResults[i];
    if (built.has(k[0]) || r?.status !== 'fulfilled' || r.value) continue;
    await fetchHere(k).then((f) => buildHere(rt.runtime, k, f), fail);
  }
}

async function finishLoad(manifest: Manifest, modelsUrl: string, runtime: Runtime, runtimeMs: number, hadHelper: boolean): Promise<Loaded> {
  const helper = runtimeStarted?.helper ?? null;
  const helperRuntimeMs = helper && hadHelper ? await helper.runtime.ready.then((r) => r.runtimeMs, () => null) : null;
  const loadReport: LoadReport = {
    totalMs: performance.now() - (loadStart as number),
    runtimeMs,
    files: readyOrder.map((key) => (built.get(key) as { report: FileReport }).report),
    helper: hadHelper ? { runtimeMs: helperRuntimeMs, fallback: helperFallback } : null,
    events: [...loadEvents],
  };
  post({ type: 'ready', runtime: runtime.info, load: loadReport });
  // Older exports' files would otherwise stay in every visitor's storage.
  if (typeof caches !== 'undefined') {
    const keep = new Set(MODEL_KEYS.flatMap((key) => {
      const spec = manifest.models[key];
      return [spec, ...(spec.web_graph ? [spec.web_graph] : [])].map((asset) => cacheKey(modelsUrl, asset));
    }));
    pruneModelCaches(caches, keep, modelsUrl).catch(() => undefined);
  }
  const models = Object.fromEntries([...built.values()].map((b) => [b.field, b.session])) as unknown as LoadedModels;
  return { manifest, tokenizer: tokenizerLoaded as PromptTokenizer, models, precomputed: precomputedOf(manifest) };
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
      throw new AssetError(file, 'network', `could not be fetched from ${url.href} (${String(error)}): check the connection, then press Retry`);
    });
    if (response.status === 404) throw new AssetError(file, 'missing', `not found at ${url.href} (HTTP 404): run the export to write public/models/`);
    if (!response.ok) throw new AssetError(file, 'network', `HTTP ${response.status} from ${url.href}`);
    try {
      return (await response.json()) as object;
    } catch {
      throw new AssetError(file, 'truncated', 'is not valid JSON (truncated or corrupted download?): re-run the export to rewrite it');
    }
  };
  const { tokenizer, tokenizer_config: configFile } = manifest.text;
  const [json, config] = await Promise.allSettled([fetchJson(tokenizer), fetchJson(configFile)]);
  if (json.status === 'rejected' || config.status === 'rejected') {
    throw new LoadFailure([json, config].flatMap((r) => (r.status === 'rejected' ? [faultOf(r.reason)] : [])));
  }
  try {
    return new PromptTokenizer(json.value, config.value, manifest.text.max_tokens);
  } catch (error) {
    const why = error instanceof Error ? error.message : String(error);
    throw new AssetError(tokenizer, 'invalid', `is not a tokenizer this page can read (${why}): re-run the export to rewrite it`);
  }
}

function errorResponse(error: unknown, id?: number): WorkerResponse {
  const message = error instanceof Error ? error.message : String(error);
  const faults = error instanceof LoadFailure ? error.faults : undefined;
  const file = error instanceof AssetError ? error.file : faults?.find((f) => f.file !== undefined)?.file;
  return {
    type: 'error',
    message,
    ...(id !== undefined ? { id } : {}),
    ...(file !== undefined ? { file } : {}),
    ...(faults ? { faults } : {}),
  };
}
