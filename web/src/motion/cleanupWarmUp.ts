/**
 * The clean-up's code compiled before the first motion needs it. V8 runs a function's first calls
 * in its interpreter and compiles it to machine code only once it has run a while: the page cleans
 * each motion once, so without this the first motion's clean-up (196 frames) takes tens of
 * milliseconds instead of about one (bench/physics.md's browser section). The page calls
 * warmUpCleanup() while the models load: a few clean-ups of a short synthetic walk, each its own
 * task (a few ms, so input and drawing go on between them), every other one of two such walks joined as a timeline joins its segments (its window
 * contacts given), so the first real one runs compiled code. The output is the same either way;
 * only the time changes.
 */
import { cleanupMotion, NUM_JOINTS } from './cleanup';
import { joinSegments, transitionFrames } from './timeline';

/** A standing figure (m, SMPL order, Y up, facing +z), feet on the floor. */
const STANDING: readonly (readonly [number, number, number])[] = [
  [0, 0.93, 0], [0.08, 0.85, 0], [-0.08, 0.85, 0], [0, 1.03, 0], [0.09, 0.48, 0.01], [-0.09, 0.48, 0.01],
  [0, 1.16, 0], [0.09, 0.08, -0.03], [-0.09, 0.08, -0.03], [0, 1.22, 0.01], [0.1, 0.02, 0.1], [-0.1, 0.02, 0.1],
  [0, 1.45, 0], [0.07, 1.38, 0], [-0.07, 1.38, 0], [0, 1.58, 0.03], [0.18, 1.4, 0], [-0.18, 1.4, 0],
  [0.22, 1.13, -0.02], [-0.22, 1.13, -0.02], [0.24, 0.88, 0.02], [-0.24, 0.88, 0.02],
];
const LEFT_LEG = [7, 10]; // ankle, toe: they follow the left foot; the knee half of it
const RIGHT_LEG = [8, 11];

/** `frames` of a walk at 1.2 m/s along +z, 1 s per stride: each foot planted half the stride and
 * swung 8 cm up the other half, the body 1 cm below the floor for a few frames (the lift), and a
 * millimetre of deterministic jitter: every stage of the clean-up has work. Float32, as the worker
 * hands motions over. */
export function warmUpWalk(frames = 40): Float32Array {
  const out = new Float32Array(frames * NUM_JOINTS * 3);
  const speed = 0.06; // m per frame at 20 fps
  const cycle = 20;
  const foot = (t: number, phase: number): [number, number] => {
    const u = t / cycle + phase;
    const k = Math.floor(u);
    const f = u - k;
    const swing = f < 0.5 ? 0 : (f - 0.5) * 2;
    const ahead = swing * swing * (3 - 2 * swing);
    return [speed * cycle * (k + ahead) - speed * cycle * phase, f < 0.5 ? 0 : 0.08 * Math.sin(Math.PI * swing)];
  };
  for (let t = 0; t < frames; t++) {
    const body = speed * t;
    const [lz, ly] = foot(t, 0);
    const [rz, ry] = foot(t, 0.5);
    const dip = t >= 10 && t < 14 ? -0.01 : 0;
    for (let j = 0; j < NUM_JOINTS; j++) {
      const [x, y, z] = STANDING[j] as readonly [number, number, number];
      let dz = body;
      let dy = dip;
      if (LEFT_LEG.includes(j)) [dz, dy] = [lz, ly + dip];
      else if (RIGHT_LEG.includes(j)) [dz, dy] = [rz, ry + dip];
      else if (j === 4) [dz, dy] = [(body + lz) / 2, ly / 2 + dip];
      else if (j === 5) [dz, dy] = [(body + rz) / 2, ry / 2 + dip];
      const jitter = 0.001 * Math.sin(t * 12.9898 + j * 78.233);
      const i = (t * NUM_JOINTS + j) * 3;
      out[i] = x + jitter;
      out[i + 1] = y + dy + jitter;
      out[i + 2] = z + dz - jitter;
    }
  }
  return out;
}

type Schedule = (run: () => void) => void;
/** The next task, not the next idle period: a page that draws every frame has few of those, and
 * the warm-up must be done before the models are (a second or more on a cold load). */
const nextTask: Schedule = (run) => void setTimeout(run, 0);

/** Runs `calls` clean-ups of warmUpWalk() (every other one of two walks joined), one per task;
 * resolves when done. 40 by default: after 20, a page's first real clean-up still took 2.5 ms
 * (V8's top tier was still compiling), after 40 1.2-2.3 ms (docs/CLEANUP.md). */
export function warmUpCleanup(calls = 40, schedule: Schedule = nextTask): Promise<void> {
  const walk = warmUpWalk();
  const frames = walk.length / (NUM_JOINTS * 3);
  return new Promise((resolve) => {
    let done = 0;
    const step = () => {
      if (done % 2 === 0) cleanupMotion(walk, frames);
      else {
        const joined = joinSegments([{ joints: walk, frames }, { joints: walk, frames }], transitionFrames());
        cleanupMotion(joined.joints, joined.frames, undefined, joined.contacts);
      }
      done += 1;
      if (done < calls) schedule(step);
      else resolve();
    };
    schedule(step);
  });
}
