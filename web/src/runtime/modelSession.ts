/**
 * How the page builds each model's ORT session, in one place for the inference worker and the
 * tests that replay Python's vectors: which file (the int8 graph or its web form), which graph
 * optimisation and which input dimensions are pinned.
 */
import type { ModelEntry, ModelKey } from '../manifest';
import type { GraphOptimization, ModelSession, Runtime } from './session';
import { externalWeights, type WebGraphEntry } from './webGraph';

/**
 * On the WASM backend a model with a web form is built from it: optimised at export, its weights
 * rebuilt from the model file (runtime/webGraph.ts), so ORT neither folds nor fuses at load. The denoiser built in 57-145 ms so against 335-526 ms for its int8 file with "all" (fresh
 * Node processes, WASM, 1 thread), outputs bit-identical; on the demo page (headless Chromium,
 * 2 threads, 4 fresh contexts each, interleaved, load 1.9-4.6) 171 vs 455 ms, and the first motion
 * drawn 2630 vs 3182 ms cold, 2340 vs 2710 ms warm (medians). WebGPU keeps the model file: the web
 * form holds CPU fusions (com.microsoft ops) that backend need not have.
 */
export async function buildModelSession(
  runtime: Runtime,
  key: ModelKey,
  spec: ModelEntry,
  bytes: Uint8Array,
  webGraphBytes: Uint8Array | null,
): Promise<ModelSession> {
  return (
    webGraphSession(runtime, spec.file, bytes, spec.web_graph, webGraphBytes) ??
    runtime.createSession(spec.file, bytes, fixedDimensionsOf(key, spec), optimizationFor(spec))
  );
}

/** The session of a model file's web form, or null where it is not to be used (see above). */
export function webGraphSession(
  runtime: Runtime,
  file: string,
  bytes: Uint8Array,
  graph: WebGraphEntry | undefined,
  graphBytes: Uint8Array | null,
): Promise<ModelSession> | null {
  if (!graph || !graphBytes || runtime.info.backend !== 'wasm') return null;
  const weights = externalWeights(bytes, graph);
  return runtime.createSession(file, graphBytes, graph.fixed_dimensions, 'disabled', [{ path: graph.weights, data: weights }]);
}

/**
 * fp32 graphs were optimised at export (web_optimize.py): built as they are, they build about a
 * third faster (measured on the decoder, fresh Node processes, 1453-2295 vs 1911-3199 ms under load)
 * and run within 4 % (16.4 vs 17.2 ms median). int8 graphs need the load-time folding of their
 * weight chains: without it the denoiser ran 2x slower.
 */
function optimizationFor(spec: ModelEntry): GraphOptimization {
  return spec.precision === 'fp32' ? 'disabled' : 'all';
}

/**
 * The pipeline feeds one sequence at a time to all but the text encoder, so every input's
 * leading symbolic dimension (manifest: "batch") is pinned to 1 there. The text encoder stays
 * free: a timeline encodes its prompts in batches (pipeline.ts encodeTexts), and its single calls
 * cost the same either way (Node, WASM, 1 thread, interleaved: 15.7 vs 15.8 ms free vs pinned).
 * The export applies the same rule to the web forms (web_graph.py pinned_dimensions), whose
 * manifest entries then carry it as fixed_dimensions.
 */
export function fixedDimensionsOf(key: ModelKey, spec: ModelEntry): Record<string, number> {
  const fixed: Record<string, number> = {};
  if (key === 'text_encoder') return fixed;
  for (const input of spec.inputs) {
    const lead = input.shape[0];
    if (typeof lead === 'string') fixed[lead] = 1;
  }
  return fixed;
}
