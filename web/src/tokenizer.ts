/**
 * Prompt -> token ids with the shipped tokenizer.json, matching Python's
 * `tokenizer(text, truncation=True, max_length=max_tokens)`.
 * @huggingface/tokenizers has no truncation of its own, so it is done here:
 * the word pieces are cut and the special tokens around them kept.
 */
import { Tokenizer } from '@huggingface/tokenizers';

export interface TokenizedPrompt {
  /** [CLS] ... [SEP] ids, at most maxTokens long (no padding: the browser runs batch 1). */
  readonly ids: readonly number[];
  /** Word pieces dropped to fit maxTokens; 0 when the prompt fits. */
  readonly droppedTokens: number;
}

export class PromptTokenizer {
  private readonly tokenizer: Tokenizer;
  /** The id that pads shorter prompts in a batch ([PAD]); the attention mask hides it. */
  readonly padId: number;

  constructor(tokenizerJson: object, tokenizerConfig: object, readonly maxTokens: number) {
    if (!Number.isInteger(maxTokens) || maxTokens < 3) {
      throw new RangeError(`max_tokens must be an integer >= 3, got ${maxTokens}`);
    }
    this.tokenizer = new Tokenizer(tokenizerJson, tokenizerConfig);
    const padToken = (tokenizerConfig as { pad_token?: unknown }).pad_token;
    this.padId = (typeof padToken === 'string' ? this.tokenizer.token_to_id(padToken) : undefined) ?? 0;
  }

  encode(text: string): TokenizedPrompt {
    const full = this.tokenizer.encode(text).ids;
    if (full.length <= this.maxTokens) return { ids: full, droppedTokens: 0 };
    const pieces = this.tokenizer.encode(text, { add_special_tokens: false }).ids;
    const prefix = specialPrefixLength(full, pieces);
    const specials = full.length - pieces.length;
    const kept = this.maxTokens - specials;
    if (kept < 1) throw new RangeError(`max_tokens ${this.maxTokens} leaves no room beside ${specials} special tokens`);
    const ids = [...full.slice(0, prefix), ...pieces.slice(0, kept), ...full.slice(prefix + pieces.length)];
    return { ids, droppedTokens: pieces.length - kept };
  }
}

/** How many special tokens precede the word pieces in the full encoding ([CLS] -> 1). */
function specialPrefixLength(full: readonly number[], pieces: readonly number[]): number {
  const specials = full.length - pieces.length;
  for (let prefix = 0; prefix <= specials; prefix++) {
    if (pieces.every((id, i) => full[prefix + i] === id)) return prefix;
  }
  throw new Error('tokenizer post-processor does not wrap the word pieces in special tokens; cannot truncate');
}
