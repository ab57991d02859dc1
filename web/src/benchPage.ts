/**
 * bench.html: the inference worker alone (no scene, no controls), so that
 * `npm run bench:web` can time onnxruntime-web without the page's rendering
 * competing for the CPU. The demo page's numbers are measured separately.
 */
import { inferenceWorker } from './inferenceWorker';
import { MotionClient, type GenerateResult, type TimelineResult } from './client';
import { loadManifest } from './loadManifest';
import type { Manifest } from './manifest';
import type { GenerateParams, LoadReport, SweepPoint } from './protocol';
import type { RuntimeInfo } from './runtime/session';
import { readSettings } from './settings';

export interface BenchHandle {
  readonly manifest: Manifest;
  readonly ready: Promise<{ runtime: RuntimeInfo; load: LoadReport }>;
  sweep(params: GenerateParams, nfes: readonly number[], repeats: number): Promise<readonly SweepPoint[] | null>;
  generate(params: GenerateParams): Promise<GenerateResult | null>;
  /** A timeline's segments in one worker request, as the demo page sends them. */
  generateTimeline(segments: readonly GenerateParams[]): Promise<TimelineResult | null>;
}

declare global {
  interface Window {
    mlctBench?: BenchHandle | { error: string };
  }
}

const status = document.getElementById('status') as HTMLElement;

async function main(): Promise<void> {
  const settings = readSettings(location.search, navigator.hardwareConcurrency);
  let resolveReady: (value: { runtime: RuntimeInfo; load: LoadReport }) => void = () => undefined;
  let rejectReady: (error: Error) => void = () => undefined;
  const ready = new Promise<{ runtime: RuntimeInfo; load: LoadReport }>((resolve, reject) => {
    resolveReady = resolve;
    rejectReady = reject;
  });
  const client = new MotionClient(inferenceWorker, {
    onProgress: () => undefined,
    onReady: (runtime, load) => {
      status.textContent = `ready: ${runtime.backend}, ${runtime.threads} thread(s)`;
      resolveReady({ runtime, load });
    },
    onLoadError: (message) => {
      status.textContent = message;
      rejectReady(new Error(message));
    },
  });
  const wasmPaths = __MLCT_ORT_DIR__ ? new URL(__MLCT_ORT_DIR__, document.baseURI).href : undefined;
  // As on the demo page (main.ts): ORT starts while the manifest is on its way.
  client.startRuntime(settings.backend, settings.threads, wasmPaths);
  const manifest = await loadManifest(new URL('models/manifest.json', document.baseURI));
  client.init(manifest, new URL('models/', document.baseURI).href, settings.backend, settings.threads, wasmPaths);
  window.mlctBench = {
    manifest,
    ready,
    sweep: (params, nfes, repeats) => client.sweep(params, nfes, repeats),
    generate: (params) => client.generate(params),
    generateTimeline: (segments) => client.generateTimeline(segments),
  };
}

main().catch((error: unknown) => {
  const message = error instanceof Error ? error.message : String(error);
  status.textContent = message;
  window.mlctBench = { error: message };
});
