import { describe, expect, it } from 'vitest';
import { readSettings } from '../../web/src/settings';

describe('page settings from the URL', () => {
  it('defaults to all cores but one (1 to 4 threads), and automatic backend choice', () => {
    expect(readSettings('', 2)).toEqual({ threads: 1, backend: 'auto', stallMs: 15_000 });
    expect(readSettings('', 4)).toEqual({ threads: 3, backend: 'auto', stallMs: 15_000 });
    expect(readSettings('', 16)).toEqual({ threads: 4, backend: 'auto', stallMs: 15_000 });
    expect(readSettings('', 0)).toEqual({ threads: 1, backend: 'auto', stallMs: 15_000 });
  });

  it('takes ?threads= and ?backend=', () => {
    expect(readSettings('?threads=1&backend=wasm', 8)).toEqual({ threads: 1, backend: 'wasm', stallMs: 15_000 });
  });

  it('takes ?stall= in seconds for slow links', () => {
    expect(readSettings('?stall=2.5', 2).stallMs).toBe(2500);
    expect(() => readSettings('?stall=0', 2)).toThrow('?stall= must be a number of seconds from 1 to 600, got "0"');
    expect(() => readSettings('?stall=soon', 2)).toThrow('?stall= must be a number of seconds from 1 to 600, got "soon"');
  });

  it('rejects bad values with a message saying what is allowed', () => {
    expect(() => readSettings('?threads=two', 2)).toThrow('?threads= must be a whole number from 1 to 64, got "two"');
    expect(() => readSettings('?threads=0', 2)).toThrow(/threads/);
    expect(() => readSettings('?backend=webgl', 2)).toThrow('?backend= must be auto, wasm or webgpu, got "webgl"');
  });
});
