/**
 * Page wiring only: manifest -> controls, viewer and worker; results -> viewer,
 * latency panel and downloads. No model maths and no runtime calls here.
 */
import { MotionClient, type GenerateResult } from './client';
import { ManifestError, type Manifest } from './manifest';
import { loadManifest } from './loadManifest';
import type { GenerateParams, LoadReport, SweepPoint } from './protocol';
import type { RuntimeInfo } from './runtime/session';
import { readSettings, type PageSettings } from './settings';
import { createControls } from './ui/controls';
import { el, formatMs } from './ui/dom';
import { createFooter } from './ui/footer';
import { createLatencyPanel } from './ui/latencyPanel';
import { createNotices, type Notices } from './ui/notices';
import { createViewer, type MotionSpec, type Viewer } from './render';
import { createDownloads } from './ui/downloads';
import { createPlaybackBar } from './ui/playbackBar';

/** What the e2e test and `npm run bench:web` read: the same calls the controls make. */
export interface ReadyInfo {
  readonly runtime: RuntimeInfo;
  readonly load: LoadReport;
}

export interface PageHandle {
  readonly ready: Promise<ReadyInfo>;
  readonly manifest: Manifest;
  generate(params?: Partial<GenerateParams>): Promise<GenerateResult | null>;
  sweep(nfes: readonly number[], repeats: number): Promise<readonly SweepPoint[] | null>;
  lastResult(): GenerateResult | null;
  /** performance.now() (ms since navigation start) when the first motion reached the viewer; null before. */
  firstMotionMs(): number | null;
}

declare global {
  interface Window {
    mlct?: PageHandle;
  }
}

const statusLine = document.getElementById('status') as HTMLElement;
const app = document.getElementById('app') as HTMLElement;

function describeRuntime(info: RuntimeInfo): string {
  const threads = info.threads === 1 ? '1 thread' : `${info.threads} threads`;
  return info.backend === 'webgpu' ? `WebGPU (onnxruntime-web ${info.ortVersion})` : `WebAssembly SIMD, ${threads} (onnxruntime-web ${info.ortVersion})`;
}

/** The inference worker and its load state, started before the manifest arrives. */
interface Boot {
  readonly client: MotionClient;
  readonly settings: PageSettings;
  readonly wasmPaths: string | undefined;
  readonly ready: Promise<ReadyInfo>;
  /** performance.now() when the models were ready; Infinity before. */
  readyAt(): number;
}

/**
 * Starts the worker and ORT's WASM start-up at once: both then overlap the manifest request,
 * the page's own script and the scene set-up instead of waiting for them.
 */
function boot(notices: Notices): Boot {
  const settings = readSettings(location.search, navigator.hardwareConcurrency);
  let readyAt = Infinity;
  let resolveReady: (value: ReadyInfo) => void = () => undefined;
  const ready = new Promise<ReadyInfo>((resolve) => (resolveReady = resolve));
  const worker = new Worker(new URL('./worker.ts', import.meta.url), { type: 'module' });
  const client = new MotionClient(worker, {
    onProgress(file, loaded, total) {
      statusLine.textContent = `Loading ${file}: ${Math.round((100 * loaded) / total)} %`;
    },
    onReady(info, load) {
      const cached = load.files.every((f) => f.fromCache) ? ' from cache' : '';
      statusLine.textContent = `${describeRuntime(info)}. Models ready in ${formatMs(load.totalMs)}${cached}.`;
      info.notices.forEach((text, i) => notices.set(`runtime-${i}`, 'warning', text));
      readyAt = performance.now();
      resolveReady({ runtime: info, load });
    },
    onLoadError(message, file) {
      statusLine.textContent = 'Models not loaded.';
      notices.set('load', 'error', file ? `Model file problem: ${message}` : message);
    },
  });
  // Builds ship ORT's runtime files under ort/ (vite.config.ts); the dev server serves them itself.
  const wasmPaths = __MLCT_ORT_DIR__ ? new URL(__MLCT_ORT_DIR__, document.baseURI).href : undefined;
  client.startRuntime(settings.backend, settings.threads, wasmPaths);
  return { client, settings, wasmPaths, ready, readyAt: () => readyAt };
}

function start(manifest: Manifest, notices: Notices, booted: Boot): PageHandle {
  const { client, settings, ready } = booted;
  const viewerBox = el('div', { attrs: { id: 'viewer' } });
  const motionLabel = el('p', { attrs: { id: 'motion-label' } });
  let latest: GenerateResult | null = null;
  let firstMotionAt: number | null = null;

  const generate = async (overrides: Partial<GenerateParams> = {}): Promise<GenerateResult | null> => {
    const params = { ...controls.read(), ...overrides };
    const sent = performance.now();
    let result: GenerateResult | null;
    try {
      result = await busy.during(client.generate(params));
    } catch (error) {
      notices.set('generate', 'error', `Generation failed: ${error instanceof Error ? error.message : String(error)}`);
      return null;
    }
    if (result === null) return null; // superseded by a newer request: never show stale motion
    notices.clear('generate');
    viewer.setMotion(result.joints, result.frames, result.fps);
    // The viewer starts paused; start it once, later motions keep the user's play/pause choice.
    if (latest === null) {
      viewer.play();
      firstMotionAt = performance.now();
    }
    latest = result;
    downloads.setMotion(result);
    showLabel(result);
    // A request sent before the models were ready waited for them: its page time means nothing.
    latency.show(result.params.prompt.trim(), result.params.nfe, result.timings, sent > booted.readyAt() ? performance.now() - sent : null);
    return result;
  };

  const showLabel = (r: GenerateResult) => {
    const p = r.params;
    const what = r.unconditional ? 'Unconditional motion (empty prompt)' : `“${p.prompt.trim()}”`;
    motionLabel.textContent = `${what}: ${(r.frames / r.fps).toFixed(1)} s, NFE ${p.nfe}, ω ${p.omega.toFixed(1)}, seed ${p.seed}`;
    motionLabel.dataset.unconditional = String(r.unconditional);
    if (r.droppedTokens > 0) {
      notices.set('truncated', 'warning', `Prompt truncated to ${manifest.text.max_tokens} tokens: the last ${r.droppedTokens} word pieces were ignored.`);
    } else notices.clear('truncated');
  };

  const sweep = async (nfes: readonly number[], repeats: number) => {
    const params = controls.read();
    const points = await busy.during(client.sweep(params, nfes, repeats)).catch((error: unknown) => {
      notices.set('generate', 'error', `Measurement failed: ${error instanceof Error ? error.message : String(error)}`);
      return null;
    });
    if (points) latency.showSweep(params.prompt.trim(), points);
    return points;
  };

  const controls = createControls(manifest, () => void generate());
  const { min: nfeMin, max: nfeMax } = manifest.controls.nfe;
  const allNfes = Array.from({ length: nfeMax - nfeMin + 1 }, (_, i) => nfeMin + i);
  const latency = createLatencyPanel(nfeMin, nfeMax, () => void sweep(allNfes, 3));
  client.init(manifest, new URL('models/', document.baseURI).href, settings.backend, settings.threads, booted.wasmPaths);
  const stage = el('div', { className: 'stage' }, [viewerBox]);
  app.replaceChildren(stage, el('div', { className: 'sidebar' }, [controls.root, latency.root]));
  const { motion } = manifest;
  const spec: MotionSpec = { jointNames: motion.joint_names, parents: motion.parents, restPose: motion.rest_pose, fps: motion.fps };
  const viewer = createViewer(viewerBox, spec);
  const busy = holdWhileComputing(viewer);
  const downloads = createDownloads(viewer, spec, (message) => notices.set('download', 'error', message));
  stage.append(createPlaybackBar(viewer), motionLabel, downloads.root);

  void generate();
  return { ready, manifest, generate, sweep, lastResult: () => latest, firstMotionMs: () => firstMotionAt };
}

/**
 * Holds the viewer's playback frames while any worker request is in flight: on a machine
 * without a GPU (SwiftShader) each frame costs as much CPU as a model call, so drawing
 * during inference only slows it down. The motion resumes from where it was.
 */
function holdWhileComputing(viewer: Viewer): { during<T>(work: Promise<T>): Promise<T> } {
  let inFlight = 0;
  return {
    async during(work) {
      if (inFlight++ === 0) viewer.setHold(true);
      try {
        return await work;
      } finally {
        if (--inFlight === 0) viewer.setHold(false);
      }
    },
  };
}

async function main(): Promise<void> {
  const notices = createNotices();
  app.before(notices.root);
  let booted: Boot;
  try {
    booted = boot(notices);
  } catch (error) {
    statusLine.textContent = 'Not started.';
    notices.set('start', 'error', error instanceof Error ? error.message : String(error));
    return;
  }
  let manifest: Manifest;
  try {
    manifest = await loadManifest(new URL('models/manifest.json', document.baseURI));
  } catch (error) {
    statusLine.textContent = 'Models not available.';
    const text = error instanceof ManifestError ? error.message : error instanceof Error ? error.message : String(error);
    notices.set('manifest', 'error', text);
    return;
  }
  document.body.append(createFooter(manifest));
  try {
    window.mlct = start(manifest, notices, booted);
  } catch (error) {
    notices.set('start', 'error', error instanceof Error ? error.message : String(error));
  }
}

void main();
