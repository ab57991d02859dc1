import { describe, expect, it } from 'vitest';
import * as playback from '../../../web/src/render/playback';

const playing = (duration: number) => playback.play(playback.initialPlayback(duration));

describe('playback', () => {
  it('does not move while paused', () => {
    expect(playback.advance(playback.initialPlayback(2), 0.5).time_s).toBe(0);
  });

  it('advances by real time times speed', () => {
    const state = playback.setSpeed(playing(4), 0.5);
    expect(playback.advance(state, 1).time_s).toBeCloseTo(0.5, 12);
  });

  it('wraps at the end when looping', () => {
    const state = playback.advance(playback.seek(playing(2), 1.9), 0.3);
    expect(state.time_s).toBeCloseTo(0.2, 12);
    expect(state.playing).toBe(true);
  });

  it('stops on the last frame without loop, and play() restarts from the beginning', () => {
    const stopped = playback.advance(playback.setLoop(playback.seek(playing(2), 1.9), false), 0.3);
    expect(stopped).toMatchObject({ time_s: 2, playing: false });
    expect(playback.play(stopped)).toMatchObject({ time_s: 0, playing: true });
  });

  it('clamps scrubbing to the motion and rejects bad values', () => {
    expect(playback.seek(playing(2), 5).time_s).toBe(2);
    expect(playback.seek(playing(2), -1).time_s).toBe(0);
    expect(() => playback.seek(playing(2), Number.NaN)).toThrow(/finite/);
    expect(() => playback.setSpeed(playing(2), 0)).toThrow(/positive/);
  });

  it('keeps a zero-length (one frame) motion at time 0', () => {
    expect(playback.advance(playing(0), 1).time_s).toBe(0);
  });
});
