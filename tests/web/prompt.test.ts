import { describe, expect, it } from 'vitest';
import { displayPrompt, isBlankPrompt, PROMPT_DISPLAY_CHARS } from '../../web/src/prompt';

describe("prompts empty in effect (the same rule as is_blank in mlct's ONNX pipeline)", () => {
  it.each([
    ['empty', ''],
    ['spaces and line breaks', ' \t\n\r '],
    ['NUL', '\u0000\u0000'],
    ['zero-width space, joiner, non-joiner, BOM, word joiner', '\u200b\u200d\u200c\ufeff\u2060'],
    ['bidi controls', '\u202e\u2066\u2069'],
    ['escape and bell', '\u001b\u0007'],
  ])('%s is blank', (_name, prompt) => {
    expect(isBlankPrompt(prompt)).toBe(true);
  });

  it.each(['a', '\u0000a\u0000', '😀', '一', '\u0301', '.'])('"%s" is not blank', (prompt) => {
    expect(isBlankPrompt(prompt)).toBe(false);
  });
});

describe('a prompt as one display line', () => {
  it('keeps a short prompt as typed, with whitespace runs as one space', () => {
    expect(displayPrompt('  a person\n\twalks  ')).toBe('a person walks');
  });

  it(`cuts past ${PROMPT_DISPLAY_CHARS} user-perceived characters with an ellipsis, emoji and accents whole`, () => {
    expect(displayPrompt('x'.repeat(10_000))).toBe(`${'x'.repeat(PROMPT_DISPLAY_CHARS)}…`);
    const family = '👨‍👩‍👧‍👦';
    expect(displayPrompt(family.repeat(200))).toBe(`${family.repeat(PROMPT_DISPLAY_CHARS)}…`);
    expect(displayPrompt('e\u0301'.repeat(200))).toBe(`${'e\u0301'.repeat(PROMPT_DISPLAY_CHARS)}…`);
  });

  it('drops invisible format characters that could reorder the caption, and costs little on a 1M-character prompt', () => {
    expect(displayPrompt('\u202ea person walks\u200b')).toBe('a person walks');
    const started = performance.now();
    expect(displayPrompt('walk '.repeat(200_000))).toMatch(/^(walk ){23}walk…$/);
    expect(performance.now() - started).toBeLessThan(200);
  });

  it('marks a cut even when the rest is only whitespace past the part read', () => {
    expect(displayPrompt(`a${' '.repeat(5_000)}b`)).toBe('a…');
  });
});
