/**
 * Playback state as a value: the viewer's animate() loop calls advance() once per
 * display frame with the clock's delta, and UI controls produce new states.
 * No hidden state, so scrub, loop and speed are tested without a renderer.
 */

export interface PlaybackState {
  /** Current time in the motion, seconds, in [0, duration_s]. */
  readonly time_s: number;
  /** Motion length, (frames - 1) / fps seconds. */
  readonly duration_s: number;
  readonly playing: boolean;
  /** Multiplier on real time; 1 is real time. Must be positive. */
  readonly speed: number;
  /** Wrap to the start at the end instead of stopping there. */
  readonly loop: boolean;
}

export function initialPlayback(duration_s: number): PlaybackState {
  return { time_s: 0, duration_s: Math.max(0, duration_s), playing: false, speed: 1, loop: true };
}

/** Moves time on by `delta_s` of real time; at the end it wraps (loop) or stops and pauses. */
export function advance(state: PlaybackState, delta_s: number): PlaybackState {
  if (!state.playing || state.duration_s === 0) return state;
  const time_s = state.time_s + Math.max(0, delta_s) * state.speed;
  if (time_s < state.duration_s) return { ...state, time_s };
  if (state.loop) return { ...state, time_s: time_s % state.duration_s };
  return { ...state, time_s: state.duration_s, playing: false };
}

/** Jumps to `time_s`, clamped to the motion. */
export function seek(state: PlaybackState, time_s: number): PlaybackState {
  if (!Number.isFinite(time_s)) throw new Error(`seek: time must be finite, got ${time_s}`);
  return { ...state, time_s: Math.min(Math.max(time_s, 0), state.duration_s) };
}

/** Starts playing; from the start if a non-looping motion had stopped at its end. */
export function play(state: PlaybackState): PlaybackState {
  const atEnd = !state.loop && state.time_s >= state.duration_s;
  return { ...state, playing: true, time_s: atEnd ? 0 : state.time_s };
}

export function pause(state: PlaybackState): PlaybackState {
  return { ...state, playing: false };
}

export function setSpeed(state: PlaybackState, speed: number): PlaybackState {
  if (!(speed > 0) || !Number.isFinite(speed)) throw new Error(`setSpeed: speed must be a positive number, got ${speed}`);
  return { ...state, speed };
}

export function setLoop(state: PlaybackState, loop: boolean): PlaybackState {
  return { ...state, loop };
}
