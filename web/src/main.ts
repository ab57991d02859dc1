/**
 * Page wiring only: manifest -> controls, viewer and worker; results -> viewer,
 * latency panel and downloads. No model maths and no runtime calls here.
 */
import type { EarlyBoot } from './earlyBoot';
import type { ClientEvents, GenerateResult, MotionClient, SweepOutcome } from './client';
import { ManifestError, MODEL_KEYS, type Manifest } from './manifest';
import { registerOfflineSupport } from './offline';
import { displayPrompt } from './prompt';
import type { GenerateParams, LoadFault, LoadReport, SweepPoint } from './protocol';
import type { RuntimeInfo } from './runtime/session';
import type { PageSettings } from './settings';
import { createControls, type Controls } from './ui/controls';
import { el, formatMs } from './ui/dom';
import { createFooter } from './ui/footer';
import { createLatencyPanel } from './ui/latencyPanel';
import { createLoadProgress, formatMB, type LoadProgress } from './ui/loadProgress';
import { createNotices, type Notices } from './ui/notices';
import { createViewer, type MotionSpec, type Viewer } from './render';
import { createDownloads } from './ui/downloads';
import { createPlaybackBar } from './ui/playbackBar';
import { cleanupMotion, DEFAULT_CLEANUP } from './motion/cleanup';
import { warmUpCleanup } from './motion/cleanupWarmUp';
import { generationSeconds, joinSegments, transitionFrames, type MotionPart } from './motion/timeline';
import { readPageState, writePageState, type SegmentSpec } from './ui/pageState';
import { createTimelinePanel } from './ui/timelinePanel';
import { createUnderstoodPanel } from './ui/understoodPanel';
import type { ShownMotion } from './ui/downloads';
import { startPath, type PathTrace, type ScreenPath } from './ui/screenPath';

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
  /** Generates the timeline panel's segments (or these) joined into one motion. */
  generateTimeline(segments?: readonly SegmentSpec[]): Promise<ShownMotion | null>;
  /** The motion on screen, cleaned or not as the page shows it; null before the first. */
  shownMotion(): ShownMotion | null;
  /** performance.now() (ms since navigation start) when the first motion's first frame was drawn; null before. */
  firstMotionMs(): number | null;
  /** The last single generation's path from the request to its first frame drawn (ui/screenPath.ts); null before. */
  lastPath(): ScreenPath | null;
  /** Main-thread ms of the viewer's last drawn frames (render/viewer.ts frameTimes). */
  frameTimes(): readonly number[];
  /** Resolves once the models are ready and the service worker stored the site (false: no service worker). */
  offlineStored(): Promise<boolean>;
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

const messageOf = (error: unknown): string => (error instanceof Error ? error.message : String(error));

/** The inference worker and its load state, started before the manifest arrives. */
interface Boot {
  readonly client: MotionClient;
  readonly settings: PageSettings;
  readonly wasmPaths: string | undefined;
  readonly ready: Promise<ReadyInfo>;
  /** performance.now() when the models were ready; Infinity before. */
  readyAt(): number;
  failed(): boolean;
  /** Shows the download panel for the manifest's files (progress arrives only after init). */
  track(manifest: Manifest): void;
  /** Called after every successful load, the first and any after a Retry. */
  onReady(listener: () => void): void;
}

/**
 * Takes over the worker that boot.ts started (with ORT's WASM start-up and the manifest request)
 * before this bundle loaded, and gives its load events to the page.
 */
function boot(notices: Notices, early: EarlyBoot): Boot {
  const { client, settings, wasmPaths } = early;
  let readyAt = Infinity;
  let failed = false;
  let progress: LoadProgress | null = null;
  /** Web-form file -> its model file, whose row in the load panel stands for both. */
  const rowOf = new Map<string, string>();
  const readyListeners: (() => void)[] = [];
  let resolveReady: (value: ReadyInfo) => void = () => undefined;
  const ready = new Promise<ReadyInfo>((resolve) => (resolveReady = resolve));
  // The status line is a live region: it hears phase changes, the panel the bytes.
  let phase = '';
  const showPhase = () => {
    const next = progress?.summary().startsWith('All ') ? 'Preparing the models…' : 'Loading the models…';
    if (next !== phase) statusLine.textContent = phase = next;
  };
  const retry = () => {
    failed = false;
    notices.clear('load');
    notices.clear('generate');
    progress?.restart();
    phase = '';
    statusLine.textContent = 'Loading the models again…';
    client.retry();
  };
  const events: ClientEvents = {
    onProgress(file, loaded) {
      progress?.progress(file, loaded);
      showPhase();
    },
    onFileStage(file, stage, note) {
      progress?.stage(file, stage, note);
      showPhase();
    },
    onReady(info, load) {
      const cached = load.files.every((f) => f.fromCache) ? ' from cache' : '';
      statusLine.textContent = `${describeRuntime(info)}. Models ready in ${formatMs(load.totalMs)}${cached}.`;
      progress?.stop();
      progress?.root.remove();
      info.notices.forEach((text, i) => notices.set(`runtime-${i}`, 'warning', text));
      readyAt = performance.now();
      resolveReady({ runtime: info, load });
      for (const listener of readyListeners) listener();
    },
    onLoadError(_message, faults) {
      failed = true;
      statusLine.textContent = 'Models not loaded.';
      // A model's web form has no row of its own: its fault marks the model's row.
      progress?.failed(new Set(faults.flatMap((f) => (f.file ? [rowOf.get(f.file) ?? f.file] : []))));
      notices.set('load', 'error', loadErrorTitle(faults), {
        items: faults.length > 1 ? faults.map((f) => f.message) : [],
        action: { label: 'Retry', run: retry },
      });
    },
  };
  return {
    client,
    settings,
    wasmPaths,
    ready,
    readyAt: () => readyAt,
    failed: () => failed,
    track(manifest) {
      for (const key of MODEL_KEYS) {
        const graph = manifest.models[key].web_graph;
        if (graph) rowOf.set(graph.file, manifest.models[key].file);
      }
      // The tokenizer's two files have no row, but count among the files a load can fail on.
      const tokenizerFiles = [manifest.text.tokenizer, manifest.text.tokenizer_config];
      progress = createLoadProgress(MODEL_KEYS.map((key) => ({ file: manifest.models[key].file, bytes: manifest.models[key].bytes })), undefined, tokenizerFiles);
      statusLine.after(progress.root);
      const total = MODEL_KEYS.reduce((sum, key) => sum + manifest.models[key].bytes, 0);
      statusLine.textContent = phase = `Loading the models (${formatMB(total)})…`;
      // What the worker said before the panel existed, then the rest as it comes.
      early.attach(events);
    },
    onReady: (listener) => void readyListeners.push(listener),
  };
}

/** One file: its own message says it all; several: a title over the list, so none waits for a reload to be found. */
function loadErrorTitle(faults: readonly LoadFault[]): string {
  if (faults.length === 1) return (faults[0] as LoadFault).message;
  return `${faults.length} problems stopped the models from loading; fix them all, then press Retry:`;
}

function start(manifest: Manifest, notices: Notices, booted: Boot): PageHandle {
  // The clean-up's code compiled while the models load, a few ms at a time (motion/cleanupWarmUp.ts).
  void warmUpCleanup();
  const { client, ready } = booted;
  const viewerBox = el('div', { attrs: { id: 'viewer' } });
  const motionLabel = el('p', { attrs: { id: 'motion-label' } });
  let latest: GenerateResult | null = null;
  /** The motion on screen before the clean-up, so the toggle re-shows it without a generation. */
  let raw: (Omit<ShownMotion, 'joints' | 'cleanup'> & { readonly joints: ArrayLike<number>; readonly caption: (Node | string)[]; readonly fromTimeline: boolean; readonly contacts?: Int8Array }) | null = null;
  let shown: ShownMotion | null = null;
  let firstMotionAt: number | null = null;
  let lastPath: ScreenPath | null = null;
  let waitingForFirstFrame = false;
  /** The request in flight and its controls: the same controls again (a double click) wait for it. */
  let inFlight: { key: string; result: Promise<GenerateResult | null> } | null = null;

  const refused = (overrides: Partial<GenerateParams>): boolean => {
    const problem = overrides.seed === undefined ? controls.problem() : null;
    if (problem) notices.set('input', 'error', problem);
    else notices.clear('input');
    return problem !== null;
  };

  const generate = (overrides: Partial<GenerateParams> = {}): Promise<GenerateResult | null> => {
    if (refused(overrides)) return Promise.resolve(null);
    if (booted.failed()) {
      notices.set('generate', 'error', 'Not generated: the models failed to load (see the message above): fix what it names, then press Retry.');
      return Promise.resolve(null);
    }
    const params = { ...controls.read(), ...overrides };
    const key = JSON.stringify(params);
    if (inFlight?.key === key) return inFlight.result;
    const result = run(params);
    inFlight = { key, result };
    void result.finally(() => {
      if (inFlight?.result === result) inFlight = null;
    });
    return result;
  };

  const run = async (params: GenerateParams): Promise<GenerateResult | null> => {
    const sent = performance.now();
    const trace = startPath(sent);
    let result: GenerateResult | null;
    try {
      result = await busy.during(client.generate(params));
    } catch (error) {
      notices.set('generate', 'error', `Generation failed: ${messageOf(error)}`);
      return null;
    }
    if (result === null) return null; // superseded by a newer request: never show stale motion
    trace.at('result');
    notices.clear('generate');
    latest = result;
    const workerMs = result.timings.totalMs;
    const cleanupMs = present({ ...result, segments: 1, caption: singleCaption(result), fromTimeline: false }, trace, (path) => (lastPath = path ?? lastPath), workerMs);
    keepInView(viewerBox);
    showTruncation(result.droppedTokens);
    understood.show(result.understood, result.unconditional);
    // A request sent before the models were ready waited for them: its page time means nothing.
    latency.show(result.params.prompt.trim(), result.params.nfe, result.timings, sent > booted.readyAt() ? performance.now() - sent : null, cleanupMs);
    trace.at('page');
    return result;
  };

  /** Shows a motion, cleaned up when the box is ticked; returns the clean-up's ms (null: off). */
  const present = (motion: NonNullable<typeof raw>, trace?: PathTrace, onDrawn?: (path: ScreenPath | null) => void, workerMs = 0): number | null => {
    raw = motion;
    let joints = Float32Array.from(motion.joints);
    let cleanupMs: number | null = null;
    if (controls.cleanup()) {
      const start = performance.now();
      joints = Float32Array.from(cleanupMotion(motion.joints, motion.frames, DEFAULT_CLEANUP, motion.contacts ?? null));
      cleanupMs = performance.now() - start;
      trace?.at('cleanup');
    }
    shown = { joints, frames: motion.frames, fps: motion.fps, params: motion.params, unconditional: motion.unconditional, cleanup: cleanupMs !== null, segments: motion.segments };
    viewer.setMotion(joints, motion.frames, motion.fps);
    trace?.at('viewer');
    const first = firstMotionAt === null && !waitingForFirstFrame;
    if (first || trace) {
      // The first frame that draws this motion: its end is the motion on screen.
      waitingForFirstFrame ||= first;
      const stop = viewer.onFrame((info) => {
        stop();
        const end = performance.now();
        if (first) firstMotionAt = end;
        trace?.drawn(info.startedAt, end);
        onDrawn?.(trace?.finish(workerMs) ?? null);
      });
    }
    // The viewer starts paused; start it once, later motions keep the user's play/pause choice.
    if (first) viewer.play();
    downloads.setMotion(shown);
    motionLabel.replaceChildren(...motion.caption);
    motionLabel.dataset.unconditional = String(motion.unconditional);
    canvas?.setAttribute('aria-label', `Skeleton performing the generated motion. ${motionLabel.textContent ?? ''}`);
    rememberInUrl();
    return cleanupMs;
  };

  const rememberInUrl = () => {
    const fromTimeline = raw?.fromTimeline ?? false;
    const single = raw && !fromTimeline ? raw.params : controls.read();
    const search = writePageState(location.search, { single, timeline: timeline.read(), cleanup: controls.cleanup(), showTimeline: fromTimeline });
    if (search !== location.search) history.replaceState(history.state, '', `${search}${location.hash}`);
  };

  const onCleanupToggle = () => {
    if (raw === null) return rememberInUrl();
    latency.setCleanup(present(raw));
  };

  let timelineRun: Promise<ShownMotion | null> | null = null;
  const generateTimeline = (segments?: readonly SegmentSpec[]): Promise<ShownMotion | null> => {
    if (segments) timeline.set(segments);
    const problem = timeline.problem();
    if (problem) {
      notices.set('input', 'error', problem);
      return Promise.resolve(null);
    }
    notices.clear('input');
    if (booted.failed()) {
      notices.set('generate', 'error', 'Not generated: the models failed to load (see the message above): fix what it names, then press Retry.');
      return Promise.resolve(null);
    }
    timelineRun ??= runTimeline(timeline.read()).finally(() => {
      timelineRun = null;
      timeline.setBusy(false);
    });
    return timelineRun;
  };

  const runTimeline = async (segments: readonly SegmentSpec[]): Promise<ShownMotion | null> => {
    timeline.setBusy(true);
    const sent = performance.now();
    const fps = manifest.motion.fps;
    const seconds = generationSeconds(segments.map((s) => s.seconds), fps);
    // Every segment in one worker request: no round trip, page work or frame between them.
    const all = async (): Promise<{ parts: MotionPart[]; segmentsMs: number[]; dropped: number } | null> => {
      const result = await client.generateTimeline(segments.map((segment, k) => ({ ...segment, seconds: seconds[k] as number })));
      if (result === null) return null;
      return { parts: [...result.parts], segmentsMs: result.timings.map((t) => t.totalMs), dropped: result.droppedTokens };
    };
    let generated: Awaited<ReturnType<typeof all>>;
    try {
      generated = await busy.during(all());
    } catch (error) {
      notices.set('generate', 'error', `Generation failed: ${messageOf(error)}`);
      return null;
    }
    if (generated === null) {
      notices.set('generate', 'warning', 'Timeline stopped: a newer request came first. Press Generate timeline to generate it.');
      return null;
    }
    const { parts, segmentsMs, dropped } = generated;
    notices.clear('generate');
    const start = performance.now();
    const joined = joinSegments(parts, transitionFrames(fps));
    const joinMs = performance.now() - start;
    const first = segments[0] as SegmentSpec;
    const params = { ...first, seconds: joined.frames / fps };
    const cleanupMs = present({ joints: joined.joints, frames: joined.frames, contacts: joined.contacts, fps, params, unconditional: false, segments: segments.length, caption: timelineCaption(segments, joined.frames / fps), fromTimeline: true });
    keepInView(viewerBox);
    showTruncation(dropped);
    understood.clear('A timeline: each segment runs on what its own prompt was understood as.');
    latency.showTimeline({ segmentsMs, joinMs, cleanupMs, pageMs: sent > booted.readyAt() ? performance.now() - sent : null });
    return shown;
  };

  const singleCaption = (r: GenerateResult): (Node | string)[] => {
    const p = r.params;
    const details = `${(r.frames / r.fps).toFixed(1)} s, NFE ${p.nfe}, ω ${p.omega.toFixed(1)}, seed ${p.seed}`;
    if (r.unconditional) return [`Empty prompt: unconditional motion. ${details}`];
    // <bdi>: a right-to-left prompt cannot reorder the numbers after it.
    return [el('bdi', { text: `“${displayPrompt(p.prompt)}”` }), `: ${details}`];
  };
  const timelineCaption = (segments: readonly SegmentSpec[], seconds: number): (Node | string)[] => {
    const parts: (Node | string)[] = [`Timeline of ${segments.length} segment${segments.length === 1 ? '' : 's'}, ${seconds.toFixed(1)} s: `];
    segments.forEach((s, k) => parts.push(...(k > 0 ? [' → '] : []), el('bdi', { text: `“${displayPrompt(s.prompt)}”` }), ` ${s.seconds.toFixed(1)} s`));
    return parts;
  };
  const showTruncation = (droppedTokens: number) => {
    if (droppedTokens > 0) {
      notices.set('truncated', 'warning', `Prompt truncated to ${manifest.text.max_tokens} tokens: the last ${droppedTokens} word pieces were ignored.`);
    } else notices.clear('truncated');
  };

  const measure = async (nfes: readonly number[], repeats: number): Promise<SweepOutcome | null> => {
    if (refused({})) return null;
    const params = controls.read();
    notices.clear('measure');
    latency.setMeasuring(true);
    let outcome: SweepOutcome | null;
    try {
      outcome = await busy.during(client.measure(params, nfes, repeats));
    } catch (error) {
      notices.set('measure', 'error', `Measurement failed: ${messageOf(error)}`);
      return null;
    } finally {
      latency.setMeasuring(false);
    }
    if (outcome === null) {
      notices.set('measure', 'warning', 'Measurement not started: a newer request came first. Press Measure to measure.');
      return null;
    }
    if (outcome.points.length > 0) latency.showSweep(params.prompt.trim(), outcome.points);
    if (outcome.stopped !== null) {
      notices.set('measure', 'warning', `Measurement stopped: ${outcome.stopped}. The chart shows the NFE values measured; press Measure to measure all ${nfes.length}.`);
    }
    return outcome;
  };
  const sweep = async (nfes: readonly number[], repeats: number) => {
    const outcome = await measure(nfes, repeats);
    return outcome && outcome.stopped === null ? outcome.points : null;
  };

  const controls: Controls = createControls(manifest, () => void generate(), () => onCleanupToggle());
  const understood = createUnderstoodPanel(manifest, (prompt) => {
    controls.setParams({ ...controls.read(), prompt });
    void generate();
  });
  const timeline = createTimelinePanel(manifest, { current: () => controls.read(), onGenerate: () => void generateTimeline(), onChange: () => (shown ? rememberInUrl() : undefined) });
  const linked = readPageState(location.search, manifest.controls);
  if (linked.single) controls.setParams(linked.single);
  controls.setCleanup(linked.cleanup);
  timeline.set(linked.timeline);
  if (linked.problem) notices.set('link', 'warning', linked.problem);
  const { min: nfeMin, max: nfeMax } = manifest.controls.nfe;
  const allNfes = Array.from({ length: nfeMax - nfeMin + 1 }, (_, i) => nfeMin + i);
  const latency = createLatencyPanel(nfeMin, nfeMax, () => void measure(allNfes, 3), manifest.quality ?? null);
  booted.track(manifest);
  const stage = el('section', { className: 'stage', attrs: { 'aria-label': 'Motion' } }, [viewerBox]);
  // Controls first in the document: the first Tab reaches the prompt, and a phone shows it first.
  app.replaceChildren(notices.root, el('div', { className: 'layout' }, [el('div', { className: 'side' }, [controls.root, understood.root, timeline.root]), stage, latency.root]));
  const { motion } = manifest;
  const spec: MotionSpec = { jointNames: motion.joint_names, parents: motion.parents, restPose: motion.rest_pose, fps: motion.fps };
  const viewer = createViewer(viewerBox, spec);
  const canvas = viewerBox.querySelector('canvas');
  canvas?.setAttribute('role', 'img');
  canvas?.setAttribute('aria-label', 'Skeleton of the generated motion (none yet).');
  const busy = holdWhileComputing(viewer, (working) => {
    controls.setBusy(working ? (booted.readyAt() < Infinity ? 'generating' : 'waiting') : 'idle');
    stage.setAttribute('aria-busy', String(working));
  });
  booted.onReady(() => {
    if (busy.working()) controls.setBusy('generating');
    // After a Retry: the first motion the failed load could not give.
    else if (shown === null) void first();
  });
  const downloads = createDownloads(viewer, spec, (message) => notices.set('download', 'error', message));
  stage.append(createPlaybackBar(viewer, manifest.motion.fps), motionLabel, downloads.root);

  // A link with a timeline reproduces the timeline; any other page starts with the single prompt.
  const first = () => (linked.showTimeline ? generateTimeline() : generate());
  void first();
  const offline = registerOfflineSupport();
  // Once the models are ready the site's files are stored for offline visits.
  const offlineStored = ready.then(() => offline.storeForOffline());
  return { offlineStored: () => offlineStored, ready, manifest, generate, sweep, lastResult: () => latest, firstMotionMs: () => firstMotionAt, lastPath: () => lastPath, frameTimes: () => viewer.frameTimes(), generateTimeline, shownMotion: () => shown };
}

/**
 * A new motion while the figure is mostly out of sight (a phone scrolled down to the controls or
 * the timeline): the figure is scrolled back into view, so the motion asked for is seen.
 */
function keepInView(viewer: HTMLElement): void {
  const box = viewer.getBoundingClientRect();
  const visible = Math.min(box.bottom, window.innerHeight) - Math.max(box.top, 0);
  if (visible < box.height / 2) viewer.scrollIntoView({ block: 'nearest' });
}

/**
 * Holds the viewer's playback frames while any worker request is in flight: on a machine
 * without a GPU (SwiftShader) each frame costs as much CPU as a model call, so drawing
 * during inference only slows it down. The motion resumes from where it was.
 */
function holdWhileComputing(viewer: Viewer, onChange: (working: boolean) => void): { during<T>(work: Promise<T>): Promise<T>; working(): boolean } {
  let inFlight = 0;
  return {
    async during(work) {
      if (inFlight++ === 0) {
        viewer.setHold(true);
        onChange(true);
      }
      try {
        return await work;
      } finally {
        if (--inFlight === 0) {
          viewer.setHold(false);
          onChange(false);
        }
      }
    },
    working: () => inFlight > 0,
  };
}

async function main(): Promise<void> {
  const notices = createNotices();
  app.replaceChildren(notices.root);
  const early = window.mlctBoot;
  if (!early || 'error' in early) {
    statusLine.textContent = 'Not started.';
    notices.set('start', 'error', early ? messageOf(early.error) : 'boot.ts did not run: load the page through index.html');
    return;
  }
  const booted = boot(notices, early);
  let manifest: Manifest;
  try {
    manifest = await early.manifest;
  } catch (error) {
    statusLine.textContent = 'Models not available.';
    notices.set('manifest', 'error', error instanceof ManifestError ? error.message : messageOf(error));
    return;
  }
  document.body.append(createFooter(manifest));
  try {
    window.mlct = start(manifest, notices, booted);
  } catch (error) {
    notices.set('start', 'error', messageOf(error));
  }
}

void main();
