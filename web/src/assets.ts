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

export type AssetFault = 'missing' | 'network' | 'truncated' | 'size' | 'checksum';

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

/** Cache name; bump the suffix if the stored layout ever changes. */
export const MODEL_CACHE_NAME = 'mlct-models-v1';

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

/**
 * Fetches `spec.file` under `baseUrl`, verified. The cache key carries the
 * sha256, so a re-exported model never hits a stale entry; only verified
 * bytes are ever stored. `cache` is null where Cache Storage is unavailable
 * (plain-http origins other than localhost).
 */
export async function loadAsset(
  baseUrl: string,
  spec: AssetSpec,
  cache: Cache | null,
  onProgress?: ProgressListener,
): Promise<LoadedAsset> {
  const url = new URL(spec.file, baseUrl);
  const key = `${url.href}?sha256=${spec.sha256}`;
  const cached = cache ? await cache.match(key) : undefined;
  if (cached) {
    const bytes = new Uint8Array(await cached.arrayBuffer());
    // Stored only after a full check; the size test catches a half-written entry.
    if (bytes.length === spec.bytes) return { bytes, fromCache: true, hashMs: 0 };
    await cache?.delete(key);
  }
  const bytes = await download(url, spec, onProgress);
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

async function download(url: URL, spec: AssetSpec, onProgress?: ProgressListener): Promise<Uint8Array> {
  let response: Response;
  try {
    response = await fetch(url, { cache: 'no-cache' });
  } catch (error) {
    throw new AssetError(spec.file, 'network', `could not be fetched from ${url.href} (${String(error)})`);
  }
  if (response.status === 404) throw new AssetError(spec.file, 'missing', `not found at ${url.href} (HTTP 404): run the export to write public/models/`);
  if (!response.ok) throw new AssetError(spec.file, 'network', `HTTP ${response.status} from ${url.href}`);
  if (!response.body) return new Uint8Array(await response.arrayBuffer());
  // Read in chunks for progress; stop early if the server sends more than the manifest allows.
  const buffer = new Uint8Array(spec.bytes + 1);
  let loaded = 0;
  const reader = response.body.getReader();
  for (;;) {
    let chunk: ReadableStreamReadResult<Uint8Array>;
    try {
      chunk = await reader.read();
    } catch (error) {
      throw new AssetError(spec.file, 'truncated', `download broke off after ${loaded} of ${spec.bytes} bytes (${String(error)})`);
    }
    if (chunk.done) break;
    const room = buffer.length - loaded;
    buffer.set(chunk.value.subarray(0, room), loaded);
    loaded += Math.min(room, chunk.value.length);
    onProgress?.(spec.file, loaded, spec.bytes);
    if (loaded > spec.bytes) {
      await reader.cancel();
      break;
    }
  }
  return buffer.subarray(0, loaded);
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
