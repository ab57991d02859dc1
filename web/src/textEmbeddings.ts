/**
 * The manifest's precomputed text embeddings (manifest.text_embeddings, written by
 * export/mlct_export/manifest.py `text_embeddings`, refreshed by `mlct export --only embeddings`):
 * the shipped text encoder's output for the unconditional prompt and the examples. With them
 * the page's first motion needs neither the 24 MB encoder nor its tokenizer, which then load
 * in the background. A prompt in the table always runs on its table entry (never on the
 * browser's own encoding of it), so the same controls always give the same motion.
 */

export interface TextEmbeddingTable {
  /** sha256 of the text encoder file the table was computed with (manifest.models.text_encoder.sha256). */
  readonly text_encoder_sha256: string;
  readonly dtype: 'float32';
  readonly byte_order: 'little';
  readonly entries: readonly {
    /** The prompt as the pipeline looks it up: trimmed. */
    readonly prompt: string;
    /** Its token count, [CLS] and [SEP] included. */
    readonly tokens: number;
    /** base64 of embedding_dim little-endian float32 values. */
    readonly embedding: string;
  }[];
}

export interface PrecomputedText {
  readonly embedding: Float32Array;
  readonly tokens: number;
}

/** Little-endian float32 values from base64 (any host byte order). */
export function decodeFloat32(base64: string): Float32Array {
  const binary = atob(base64);
  if (binary.length % 4 !== 0) throw new Error(`${binary.length} bytes is not a whole number of float32 values`);
  const view = new DataView(new ArrayBuffer(binary.length));
  for (let i = 0; i < binary.length; i++) view.setUint8(i, binary.charCodeAt(i));
  const out = new Float32Array(binary.length / 4);
  for (let i = 0; i < out.length; i++) out[i] = view.getFloat32(i * 4, true);
  return out;
}

/**
 * Problems with manifest.text_embeddings (none when absent: older exports have no table).
 * A table for another text encoder is refused, as its embeddings would not be that encoder's.
 */
export function textEmbeddingProblems(root: Record<string, unknown>, embeddingDim: unknown, encoderSha: unknown): string[] {
  if (!('text_embeddings' in root)) return [];
  const p = 'text_embeddings';
  const table = root.text_embeddings as Partial<TextEmbeddingTable> | null;
  if (typeof table !== 'object' || table === null || Array.isArray(table)) return [`${p} must be an object`];
  const problems: string[] = [];
  if (table.dtype !== 'float32' || table.byte_order !== 'little') problems.push(`${p} must hold little-endian float32 ("dtype": "float32", "byte_order": "little")`);
  if (typeof encoderSha === 'string' && table.text_encoder_sha256 !== encoderSha) {
    problems.push(`${p} was computed with another text encoder (sha256 ${String(table.text_encoder_sha256)}, the manifest's is ${encoderSha}): run \`mlct export --only embeddings\``);
  }
  if (!Array.isArray(table.entries)) return [...problems, `${p}.entries must be an array`];
  table.entries.forEach((entry, i) => {
    const at = `${p}.entries[${i}]`;
    if (typeof entry?.prompt !== 'string') problems.push(`${at}.prompt must be a string`);
    if (!Number.isInteger(entry?.tokens) || (entry?.tokens ?? 0) < 2) problems.push(`${at}.tokens must be an integer >= 2`);
    let length = -1;
    try {
      length = decodeFloat32(String(entry?.embedding)).length;
    } catch {
      // reported below
    }
    if (typeof embeddingDim === 'number' && length !== embeddingDim) problems.push(`${at}.embedding must be base64 of ${embeddingDim} float32 values`);
  });
  return problems;
}

/** The table as the pipeline reads it: trimmed prompt -> embedding (decoded once). */
export function precomputedTexts(table: TextEmbeddingTable | undefined): ReadonlyMap<string, PrecomputedText> {
  const out = new Map<string, PrecomputedText>();
  for (const entry of table?.entries ?? []) out.set(entry.prompt.trim(), { embedding: decodeFloat32(entry.embedding), tokens: entry.tokens });
  return out;
}
