/**
 * Model files: download, check against the manifest (size, then sha256 with
 * crypto.subtle) and keep in Cache Storage so the second visit skips the network.
 * Errors always name the file, so the page can tell the user what to fix.
 */

export interface AssetSpec {
  /** File name beside manifest.json, e.g. "denoiser.onnx". */
  readonly file: string;
  readonly bytes: number;
  readonly sha256: string;
}

/** stalled: no data within the stall timeout on every try; invalid: the bytes arrived but are not what the page can read. */
export type AssetFault = 'missing' | 'network' | 'stalled' | 'truncated' | 'size' | 'checksum' | 'invalid';

export class AssetError extends Error {
  constructor(
    readonly file: string,
    readonly fault: AssetFault,
    /** The message without the file name (so another worker can rebuild this error). */
    readonly detail: string,
  ) {
    super(`${file}: ${detail}`);
    this.name = 'AssetError';
  }
}

/** Cache name; bump the suffix if the stored layout ever changes (pruneModelCaches drops the old ones). */
export const MODEL_CACHE_NAME = 'mlct-models-v1';
const MODEL_CACHE_PREFIX = 'mlct-models-';

/**
 * A download that sends nothing for this long is aborted and tried again. Long enough for a
 * slow mobile link between two chunks (they arrive every few ms to a few hundred ms), short
 * enough that a dead connection is noticed while the user still waits.
 */
export const STALL_TIMEOUT_MS = 15_000;
/** Tries per file before the page reports it; a retry resumes where the last one stopped where the server allows. */
export const DOWNLOAD_ATTEMPTS = 3;

export async function sha256Hex(bytes: Uint8Array): Promise<string> {
  const digest = await crypto.subtle.digest('SHA-256', bytes as Uint8Array<ArrayBuffer>);
  return Array.from(new Uint8Array(digest), (b) => b.toString(16).padStart(2, '0')).join('');
}

/** Throws an AssetError unless `bytes` is exactly the file the manifest describes. */
export async function verifyAsset(spec: AssetSpec, bytes: Uint8Array): Promise<void> {
  if (bytes.length < spec.bytes) {
    throw new AssetError(spec.file, 'truncated', `truncated: ${bytes.length} of ${spec.bytes} bytes (re-download or re-export it)`);
  }
  if (bytes.length > spec.bytes) {
    throw new AssetError(spec.file, 'size', `has ${bytes.length} bytes, the manifest says ${spec.bytes} (file and manifest.json are out of step)`);
  }
  const actual = await sha256Hex(bytes);
  if (actual !== spec.sha256) {
    throw new AssetError(spec.file, 'checksum', `sha256 ${actual} does not match the manifest's ${spec.sha256} (file changed or corrupted)`);
  }
}

export interface LoadedAsset {
  readonly bytes: Uint8Array;
  readonly fromCache: boolean;
  /** Time spent in the sha256 check, ms (0 from the cache, which holds verified bytes only). */
  readonly hashMs: number;
}

export type ProgressListener = (file: string, loadedBytes: number, totalBytes: number) => void;

/** cached: served from Cache Storage; retrying: a try failed (note says why); checking: all bytes in, sha256 running. */
export type AssetStage = 'cached' | 'retrying' | 'checking';
export type StageListener = (file: string, stage: AssetStage, note?: string) => void;

export interface DownloadPolicy {
  readonly stallMs: number;
  readonly attempts: number;
}

export const DEFAULT_POLICY: DownloadPolicy = { stallMs: STALL_TIMEOUT_MS, attempts: DOWNLOAD_ATTEMPTS };

export interface LoadOptions {
  readonly onProgress?: ProgressListener;
  readonly onStage?: StageListener;
  readonly policy?: DownloadPolicy;
}

/** The Cache Storage key of a file: the sha256 in it means a re-exported model never hits a stale entry. */
export function cacheKey(baseUrl: string, spec: AssetSpec): string {
  return `${new URL(spec.file, baseUrl).href}?sha256=${spec.sha256}`;
}

/**
 * Fetches `spec.file` under `baseUrl`, verified; only verified bytes are ever stored.
 * `cache` is null where Cache Storage is unavailable (plain-http origins other than localhost).
 */
export async function loadAsset(baseUrl: string, spec: AssetSpec, cache: Cache | null, options: LoadOptions = {}): Promise<LoadedAsset> {
  const url = new URL(spec.file, baseUrl);
  const key = cacheKey(baseUrl, spec);
  const cached = cache ? await cache.match(key) : undefined;
  if (cached) {
    const bytes = new Uint8Array(await cached.arrayBuffer());
    // Stored only after a full check; the size test catches a half-written entry.
    if (bytes.length === spec.bytes) {
      options.onStage?.(spec.file, 'cached');
      return { bytes, fromCache: true, hashMs: 0 };
    }
    await cache?.delete(key);
  }
  const bytes = await download(url, spec, options);
  options.onStage?.(spec.file, 'checking');
  const hashStart = performance.now();
  await verifyAsset(spec, bytes);
  const hashMs = performance.now() - hashStart;
  if (cache) {
    // Not awaited: writing 35 MB to disk only helps the next visit, so it must not delay this
    // one. The Response takes its own copy of the bytes now, so the caller may hand them on.
    cache.put(key, new Response(bytes as Uint8Array<ArrayBuffer>, { headers: { 'Content-Type': 'application/octet-stream' } })).catch(() => {
      // A full disk or a private window refuses storage; the page still works uncached.
    });
  }
  return { bytes, fromCache: false, hashMs };
}

const MB = 1e6;
const mb = (bytes: number): string => (bytes / MB).toFixed(1);

/** A try that failed in a way another try may not (no data in time, connection dropped). */
class TransientFailure extends Error {}

/** Tries up to policy.attempts times; each retry asks only for the bytes still missing (HTTP Range). */
async function download(url: URL, spec: AssetSpec, options: LoadOptions): Promise<Uint8Array> {
  const policy = options.policy ?? DEFAULT_POLICY;
  // One byte of room past the manifest's size, to notice a server sending more.
  const got = { buffer: new Uint8Array(spec.bytes + 1), loaded: 0 };
  for (let attempt = 1; ; attempt++) {
    try {
      await fetchInto(url, spec, got, policy.stallMs, options.onProgress);
      return got.buffer.subarray(0, got.loaded);
    } catch (error) {
      if (!(error instanceof TransientFailure)) throw error;
      if (attempt >= policy.attempts) {
        const fault = error.message.startsWith('no data') ? 'stalled' : 'network';
        const tries = policy.attempts === 1 ? '1 try' : `${policy.attempts} tries`;
        throw new AssetError(spec.file, fault, `download failed after ${tries} (${error.message}; ${mb(got.loaded)} of ${mb(spec.bytes)} MB received): check the connection, then press Retry`);
      }
      options.onStage?.(spec.file, 'retrying', `try ${attempt + 1} of ${policy.attempts} (${error.message})`);
    }
  }
}

/**
 * One HTTP try, writing into `got` from `got.loaded` on (kept when the try fails, so the next
 * one resumes there). A watchdog aborts the request when neither headers nor a chunk arrive
 * for `stallMs`.
 */
async function fetchInto(
  url: URL,
  spec: AssetSpec,
  got: { readonly buffer: Uint8Array; loaded: number },
  stallMs: number,
  onProgress?: ProgressListener,
): Promise<void> {
  const controller = new AbortController();
  let stalled = false;
  let timer: ReturnType<typeof setTimeout> | undefined;
  let lastData = performance.now();
  const arm = () => {
    lastData = performance.now();
    clearTimeout(timer);
    // The verdict waits one more task: on a thread that was busy for a while, a chunk that
    // came in meanwhile is queued behind this timer and must not count as silence.
    timer = setTimeout(() => (timer = setTimeout(verdict, 0)), stallMs);
  };
  const verdict = () => {
    // Timers may fire a fraction of a millisecond early: wait out the rest.
    const left = stallMs - (performance.now() - lastData);
    if (left > 1) {
      timer = setTimeout(verdict, left);
      return;
    }
    stalled = true;
    controller.abort();
  };
  const why = (error: unknown) => (stalled ? `no data for ${stallMs / 1000} s` : `connection lost: ${String(error)}`);
  arm();
  try {
    let response: Response;
    try {
      const resuming = got.loaded > 0;
      const headers: Record<string, string> = resuming ? { Range: `bytes=${got.loaded}-` } : {};
      // A resumed try bypasses the HTTP cache: the earlier bytes are in `got`, and Chromium's
      // sparse entry of a cut-off response would otherwise split the range into a revalidation
      // of the piece it kept plus a request for the rest.
      response = await fetch(url, { cache: resuming ? 'no-store' : 'no-cache', signal: controller.signal, headers });
    } catch (error) {
      throw new TransientFailure(stalled ? why(error) : `could not be fetched from ${url.href} (${String(error)})`);
    }
    if (response.status === 404) throw new AssetError(spec.file, 'missing', `not found at ${url.href} (HTTP 404): run the export to write public/models/`);
    if (!response.ok) throw new AssetError(spec.file, 'network', `HTTP ${response.status} from ${url.href}`);
    // A server that ignores Range sends the whole file again (200): start over.
    if (!(response.status === 206 && resumesAt(response, got.loaded))) got.loaded = 0;
    const { buffer } = got;
    if (!response.body) {
      const all = new Uint8Array(await response.arrayBuffer());
      const room = Math.min(all.length, buffer.length - got.loaded);
      buffer.set(all.subarray(0, room), got.loaded);
      got.loaded += room;
      return;
    }
    const reader = response.body.getReader();
    for (;;) {
      let chunk: ReadableStreamReadResult<Uint8Array>;
      try {
        chunk = await reader.read();
      } catch (error) {
        throw new TransientFailure(why(error));
      }
      if (chunk.done) return;
      arm();
      const room = buffer.length - got.loaded;
      buffer.set(chunk.value.subarray(0, room), got.loaded);
      got.loaded += Math.min(room, chunk.value.length);
      onProgress?.(spec.file, Math.min(got.loaded, spec.bytes), spec.bytes);
      if (got.loaded > spec.bytes) {
        await reader.cancel();
        return;
      }
    }
  } finally {
    clearTimeout(timer);
  }
}

/** True when a 206 answer starts at `offset` (Content-Range: bytes offset-end/size). */
function resumesAt(response: Response, offset: number): boolean {
  const range = /^bytes (\d+)-/.exec(response.headers.get('Content-Range') ?? '');
  return range !== null && Number(range[1]) === offset;
}

/** Opens the model cache, or null where Cache Storage is missing or refused. */
export async function openModelCache(): Promise<Cache | null> {
  if (typeof caches === 'undefined') return null;
  try {
    return await caches.open(MODEL_CACHE_NAME);
  } catch {
    return null;
  }
}

/**
 * Removes every stored model under `scope` (the models folder's URL) that the current
 * manifest does not name, i.e. older exports' files kept under another sha256, and model
 * caches of older layouts. Other folders on the same origin (another deployment) are left
 * alone. Returns what was removed.
 */
export async function pruneModelCaches(storage: CacheStorage, keep: ReadonlySet<string>, scope: string): Promise<string[]> {
  const removed: string[] = [];
  for (const name of await storage.keys()) {
    if (name.startsWith(MODEL_CACHE_PREFIX) && name !== MODEL_CACHE_NAME) {
      await storage.delete(name);
      removed.push(name);
    }
  }
  const cache = await storage.open(MODEL_CACHE_NAME);
  for (const request of await cache.keys()) {
    if (keep.has(request.url) || !request.url.startsWith(scope)) continue;
    await cache.delete(request);
    removed.push(request.url);
  }
  return removed;
}
