/**
 * Prompt rules shared by the page and the inference worker: which prompts are empty in
 * effect, and how a prompt of any length is shown in one short line.
 */

/**
 * True when the prompt holds nothing the text encoder reads: only whitespace, control
 * characters (NUL, ...) and invisible format characters (zero-width spaces and joiners, BOM).
 * The tokenizer drops them all, so such a prompt is the unconditional one. The same rule as
 * is_blank in mlct's ONNX pipeline (Python's isspace, categories Cc and Cf).
 */
export function isBlankPrompt(prompt: string): boolean {
  return /^[\s\p{Cc}\p{Cf}]*$/u.test(prompt);
}

/** Characters of a prompt shown in captions; the rest is marked with an ellipsis. */
export const PROMPT_DISPLAY_CHARS = 120;

/**
 * The prompt as one display line: runs of whitespace and control characters become one
 * space, invisible format characters go, and past `limit` user-perceived characters (emoji and accents kept whole) it ends in "…".
 */
export function displayPrompt(prompt: string, limit = PROMPT_DISPLAY_CHARS): string {
  // Only the start matters, so a 1M-character prompt costs no more than a short one
  // (32 code units a character: room for long emoji sequences).
  const segmenter = new Intl.Segmenter(undefined, { granularity: 'grapheme' });
  let head = prompt.slice(0, limit * 32 + 64);
  const headCut = head.length < prompt.length;
  // Where the head was cut, its last character may be half of one: leave it out.
  if (headCut) head = head.slice(0, [...segmenter.segment(head)].pop()?.index ?? 0);
  // Format characters go (bidi overrides could reorder the caption around the prompt), except
  // the zero-width joiner that holds emoji sequences together.
  const flat = head.replace(/[\s\p{Cc}]+/gu, ' ').replace(/(?!\u200d)\p{Cf}/gu, '').replace(/ {2,}/g, ' ').trim();
  const graphemes = [...segmenter.segment(flat)].map((s) => s.segment);
  if (!headCut && graphemes.length <= limit) return flat;
  return `${graphemes.slice(0, limit).join('').trimEnd()}…`;
}
