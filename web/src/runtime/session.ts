/**
 * The only module that touches onnxruntime-web. It picks the execution
 * provider (WebGPU when an adapter exists, WASM otherwise), sets the thread
 * count from cross-origin isolation, runs calls one at a time and frees every
 * tensor it creates. Callers see plain typed arrays, never ORT objects.
 */
import type * as Ort from 'onnxruntime-web';
import { AssetError } from '../assets';

export type BackendChoice = 'auto' | 'wasm' | 'webgpu';
export type Backend = 'wasm' | 'webgpu';

export interface RuntimeOptions {
  readonly backend: BackendChoice;
  /** Wanted WASM threads; the runtime drops to 1 without cross-origin isolation. */
  readonly threads: number;
  /**
   * URL prefix of the ort-wasm-simd-threaded.* files in production builds.
   * Undefined in the dev server and Node, where ORT finds them beside its own module.
   */
  readonly wasmPaths?: string;
}

export interface RuntimeInfo {
  readonly backend: Backend;
  readonly threads: number;
  readonly crossOriginIsolated: boolean;
  readonly ortVersion: string;
  /** Things the user should know, e.g. why only one thread runs. */
  readonly notices: readonly string[];
}

/** A tensor as the rest of the app sees it: row-major data and its shape. */
export interface TensorData {
  readonly data: Float32Array | BigInt64Array;
  readonly dims: readonly number[];
}

export interface ModelSession {
  readonly inputNames: readonly string[];
  readonly outputNames: readonly string[];
  run(feeds: Readonly<Record<string, TensorData>>): Promise<Record<string, Float32Array>>;
  release(): Promise<void>;
}

/**
 * onnxruntime's graph optimisation when it builds a model's ORT object. "all" (the default) folds
 * constants, e.g. the int8 weight chains (web_optimize.py), and fuses ops for the CPU kernels;
 * "disabled" runs the graph as the export stored it, already through onnxruntime's basic passes.
 */
export type GraphOptimization = 'all' | 'disabled';

/** A graph's external data: the file name the graph gives it and its bytes (runtime/webGraph.ts). */
export interface ExternalData {
  readonly path: string;
  readonly data: Uint8Array;
}

export interface Runtime {
  readonly info: RuntimeInfo;
  /**
   * `fixedDimensions` pins symbolic input dimensions (e.g. `{ batch: 1 }`), so ORT plans
   * shapes and memory once for them instead of at every run. Runs must then use those sizes.
   */
  createSession(
    name: string,
    bytes: Uint8Array,
    fixedDimensions?: Readonly<Record<string, number>>,
    optimization?: GraphOptimization,
    externalData?: readonly ExternalData[],
  ): Promise<ModelSession>;
}

/**
 * A one-node ONNX graph (Identity, float32 [1], opset 17, 76 bytes). ORT starts its WASM
 * runtime (compile, thread pool) only when the first session is created; creating this
 * one at once lets that start-up overlap the model downloads.
 */
const WARM_UP_MODEL_BASE64 = 'CAgSBG1sY3Q6PAoQCgF4EgF5IghJZGVudGl0eRIGd2FybXVwWg8KAXgSCgoICAESBAoCCAFiDwoBeRIKCggIARIECgIIAUIECgAQEQ==';

function providersFor(backend: Backend): Ort.InferenceSession.ExecutionProviderConfig[] {
  return backend === 'webgpu' ? ['webgpu', 'wasm'] : ['wasm'];
}

/** Imports the ORT build for a backend; only this file names the packages. */
async function importOrt(backend: Backend): Promise<typeof Ort> {
  return backend === 'webgpu' ? import('onnxruntime-web/webgpu') : import('onnxruntime-web/wasm');
}

async function webGpuAvailable(): Promise<boolean> {
  const gpu = (globalThis.navigator as Navigator & { gpu?: { requestAdapter(): Promise<unknown> } } | undefined)?.gpu;
  if (!gpu) return false;
  try {
    return (await gpu.requestAdapter()) !== null;
  } catch {
    return false;
  }
}

const ISOLATION_HOW =
  'Serve it with "Cross-Origin-Opener-Policy: same-origin" and "Cross-Origin-Embedder-Policy: require-corp" for multi-threaded inference.';

/**
 * Threads ORT may use, and the notice for a page that is not cross-origin isolated: said
 * even when one thread was wanted anyway (the default on 2 cores), since ?threads=N and
 * the page's stale-request check (client.ts) both need isolation.
 */
export function threadPlan(wanted: number, isolated: boolean): { threads: number; isolated: boolean; notices: string[] } {
  if (!Number.isInteger(wanted) || wanted < 1) throw new RangeError(`threads must be a positive integer, got ${wanted}`);
  if (isolated) return { threads: wanted, isolated, notices: [] };
  const lead = wanted > 1
    ? `Running on one thread instead of ${wanted}: this page is not cross-origin isolated, so SharedArrayBuffer is unavailable.`
    : 'Running on one thread (the default on this device): this page is not cross-origin isolated, so more threads are unavailable.';
  return { threads: 1, isolated, notices: [`${lead} ${ISOLATION_HOW}`] };
}

/** Loads ORT, fixes its global settings and starts its WASM runtime; call once per worker. */
export async function initRuntime(options: RuntimeOptions): Promise<Runtime> {
  const plan = threadPlan(options.threads, globalThis.crossOriginIsolated === true && typeof SharedArrayBuffer !== 'undefined');
  const notices = [...plan.notices];
  let backend: Backend = 'wasm';
  if (options.backend !== 'wasm') {
    if (await webGpuAvailable()) backend = 'webgpu';
    else if (options.backend === 'webgpu') notices.push('WebGPU was requested but no adapter is available; using WebAssembly.');
  }
  const ort = await importOrt(backend).catch(async (error: unknown) => {
    throw await explainImportFailure(error);
  });
  ort.env.wasm.numThreads = plan.threads;
  // We already run inside a worker; ORT's own proxy worker would only add a hop.
  ort.env.wasm.proxy = false;
  if (options.wasmPaths !== undefined) ort.env.wasm.wasmPaths = options.wasmPaths;
  ort.env.logLevel = 'error';
  const warmUpModel = Uint8Array.from(atob(WARM_UP_MODEL_BASE64), (c) => c.charCodeAt(0));
  try {
    await (await ort.InferenceSession.create(warmUpModel, { executionProviders: providersFor(backend) })).release();
  } catch (error) {
    throw await explainStartFailure(error, backend, options.wasmPaths);
  }
  const info: RuntimeInfo = {
    backend,
    threads: plan.threads,
    crossOriginIsolated: plan.isolated,
    ortVersion: ort.env.versions.web ?? 'unknown',
    notices,
  };
  return {
    info,
    createSession: (name, bytes, fixedDimensions = {}, optimization = 'all', externalData = []) =>
      createSession(ort, backend, name, bytes, fixedDimensions, optimization, externalData),
  };
}

/**
 * A failed dynamic import says only "Failed to fetch dynamically imported module: <url>".
 * Fetching that URL again names the HTTP status and what to do.
 */
export async function explainImportFailure(error: unknown): Promise<Error> {
  const raw = error instanceof Error ? error.message : String(error);
  const what = "onnxruntime's JavaScript loader";
  const url = /\bhttps?:\/\/\S+/.exec(raw)?.[0];
  if (!url) return new Error(`${what} could not be loaded (${raw}): press Retry, and if it persists reload the page`);
  const file = new URL(url).pathname.split('/').pop() || url;
  let response: Response;
  try {
    response = await fetch(url, { cache: 'no-store' });
  } catch (fetchError) {
    return new AssetError(file, 'network', `could not be fetched from ${url} (${String(fetchError)}): ${what} needs the network once: check the connection, then press Retry`);
  }
  await response.body?.cancel();
  if (response.status === 404) return new AssetError(file, 'missing', `not found at ${url} (HTTP 404): ${what} is missing from the server: deploy web/dist whole, its assets/ folder included, then press Retry`);
  if (!response.ok) return new AssetError(file, 'network', `HTTP ${response.status} from ${url}: the server failed to send ${what}: fix the server, then press Retry`);
  return new AssetError(file, 'invalid', `${what} at ${url} did not run (${raw}): press Retry, and if it persists deploy web/dist whole again`);
}

/** The files ORT fetches from wasmPaths at start-up, per build (vite.config.ts ORT_RUNTIME_FILES). */
const ORT_START_FILES: Readonly<Record<Backend, readonly string[]>> = {
  wasm: ['ort-wasm-simd-threaded.mjs', 'ort-wasm-simd-threaded.wasm'],
  webgpu: ['ort-wasm-simd-threaded.asyncify.mjs', 'ort-wasm-simd-threaded.asyncify.wasm'],
};

const WASM_MAGIC = [0x00, 0x61, 0x73, 0x6d];

/**
 * ORT's own start-up errors ("no available backend found ... expected magic word") name no
 * file. Fetching its runtime files again finds the one at fault and its HTTP status.
 */
export async function explainStartFailure(error: unknown, backend: Backend, wasmPaths: string | undefined): Promise<Error> {
  const raw = error instanceof Error ? error.message : String(error);
  const fix = 'onnxruntime cannot start without it: deploy web/dist whole, its ort/ folder included, then press Retry';
  for (const file of wasmPaths ? ORT_START_FILES[backend] : []) {
    const url = new URL(file, wasmPaths).href;
    let response: Response;
    try {
      response = await fetch(url, { cache: 'no-cache' });
    } catch (fetchError) {
      return new AssetError(file, 'network', `could not be fetched from ${url} (${String(fetchError)}): ${fix}`);
    }
    if (response.status === 404) return new AssetError(file, 'missing', `not found at ${url} (HTTP 404): ${fix}`);
    if (!response.ok) return new AssetError(file, 'network', `HTTP ${response.status} from ${url}: ${fix}`);
    if (file.endsWith('.wasm')) {
      const head = await firstBytes(response, WASM_MAGIC.length);
      if (!WASM_MAGIC.every((b, i) => head[i] === b)) {
        const type = response.headers.get('Content-Type') ?? 'no Content-Type';
        return new AssetError(file, 'invalid', `at ${url} is not WebAssembly (${type}, first bytes ${hex(head)}): ${fix}`);
      }
    } else await response.body?.cancel();
  }
  return new Error(`onnxruntime-web could not start (${raw}): press Retry, and if it persists try ?backend=wasm`);
}

async function firstBytes(response: Response, count: number): Promise<Uint8Array> {
  if (!response.body) return new Uint8Array(await response.arrayBuffer()).subarray(0, count);
  const reader = response.body.getReader();
  const chunk = await reader.read();
  await reader.cancel();
  return (chunk.value ?? new Uint8Array(0)).subarray(0, count);
}

const hex = (bytes: Uint8Array): string => Array.from(bytes, (b) => b.toString(16).padStart(2, '0')).join(' ') || 'none';

async function createSession(
  ort: typeof Ort,
  backend: Backend,
  name: string,
  bytes: Uint8Array,
  fixedDimensions: Readonly<Record<string, number>>,
  optimization: GraphOptimization,
  externalData: readonly ExternalData[],
): Promise<ModelSession> {
  const providers = providersFor(backend);
  let session: Ort.InferenceSession;
  try {
    session = await ort.InferenceSession.create(bytes, {
      executionProviders: providers,
      graphOptimizationLevel: optimization,
      freeDimensionOverrides: { ...fixedDimensions },
      ...(externalData.length > 0 ? { externalData: externalData.map((d) => ({ path: d.path, data: d.data })) } : {}),
    });
  } catch (error) {
    throw new Error(`${name}: onnxruntime could not load the model (${error instanceof Error ? error.message : String(error)})`);
  }
  // ORT sessions fail when two runs overlap, so every run waits for the one before it.
  let queue: Promise<unknown> = Promise.resolve();
  const runNow = async (feeds: Readonly<Record<string, TensorData>>): Promise<Record<string, Float32Array>> => {
    const tensors: Record<string, Ort.Tensor> = {};
    for (const [key, value] of Object.entries(feeds)) {
      tensors[key] = value.data instanceof Float32Array
        ? new ort.Tensor('float32', value.data, value.dims)
        : new ort.Tensor('int64', value.data, value.dims);
    }
    let results: Ort.InferenceSession.OnnxValueMapType | undefined;
    try {
      results = await session.run(tensors);
      const out: Record<string, Float32Array> = {};
      for (const outputName of session.outputNames) {
        const tensor = results[outputName];
        if (!tensor || tensor.type !== 'float32') throw new Error(`${name}: output "${outputName}" is not float32`);
        // getData copies off the GPU when needed; slice() detaches it from ORT's buffers.
        out[outputName] = (await tensor.getData() as Float32Array).slice();
      }
      return out;
    } finally {
      for (const tensor of Object.values(tensors)) tensor.dispose();
      if (results) for (const tensor of Object.values(results)) tensor.dispose();
    }
  };
  return {
    inputNames: session.inputNames,
    outputNames: session.outputNames,
    run(feeds) {
      const result = queue.then(() => runNow(feeds));
      queue = result.catch(() => undefined);
      return result;
    },
    release: () => session.release(),
  };
}
