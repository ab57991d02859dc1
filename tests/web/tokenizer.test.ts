import { join } from 'node:path';
import { describe, expect, it } from 'vitest';
import { validateManifest } from '../../web/src/manifest';
import { PromptTokenizer } from '../../web/src/tokenizer';
import { MODELS_DIR, missingReason, modelsPresent, readJson, vectorCases, vectorsPresent } from './helpers/files';

interface TokenizerCase {
  text: string;
  input_ids: number[];
  attention_mask: number[];
  truncated: boolean;
}

const have = modelsPresent() && vectorsPresent('tokenizer.json');
const note = have ? '' : ` (skipped: ${missingReason(modelsPresent() ? 'tests/vectors/tokenizer.json' : 'public/models/manifest.json')})`;

function shippedTokenizer(): PromptTokenizer {
  const manifest = validateManifest(readJson(join(MODELS_DIR, 'manifest.json')));
  return new PromptTokenizer(
    readJson(join(MODELS_DIR, manifest.text.tokenizer)) as object,
    readJson(join(MODELS_DIR, manifest.text.tokenizer_config)) as object,
    manifest.text.max_tokens,
  );
}

describe.skipIf(!have)(`tokenizer (shipped tokenizer.json)${note}`, () => {
  it("gives Python's ids on tests/vectors/tokenizer.json", () => {
    const tokenizer = shippedTokenizer();
    const cases = vectorCases<TokenizerCase>('tokenizer.json');
    expect(cases.length).toBeGreaterThan(0);
    for (const c of cases) {
      // Python may pad to max_tokens; the browser runs batch 1 unpadded, so compare the unmasked ids.
      const real = c.attention_mask.filter((m) => m === 1).length;
      expect(c.attention_mask.slice(0, real).every((m) => m === 1), `"${c.text}": padding only at the end`).toBe(true);
      const encoded = tokenizer.encode(c.text);
      expect(encoded.ids, `ids of ${JSON.stringify(c.text.slice(0, 60))}`).toEqual(c.input_ids.slice(0, real));
      expect(encoded.droppedTokens > 0, `truncated flag of ${JSON.stringify(c.text.slice(0, 60))}`).toBe(c.truncated);
    }
  });

  it('covers an over-long prompt and keeps [SEP] after truncation', () => {
    const tokenizer = shippedTokenizer();
    const long = 'walk '.repeat(3 * tokenizer.maxTokens);
    const encoded = tokenizer.encode(long);
    expect(encoded.ids).toHaveLength(tokenizer.maxTokens);
    expect(encoded.droppedTokens).toBe(3 * tokenizer.maxTokens - (tokenizer.maxTokens - 2));
    expect(encoded.ids.at(-1)).toBe(tokenizer.encode('').ids.at(-1));
  });

  it('encodes the empty (unconditional) prompt as [CLS] [SEP]', () => {
    expect(shippedTokenizer().encode('').ids).toHaveLength(2);
  });
});
