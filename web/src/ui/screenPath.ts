/**
 * The slider-to-screen path of one generation, timed on the main thread: from the control's
 * change (the request leaves the page) to the end of the first animation frame that draws the
 * new motion. Each step is also a performance mark ("mlct:<step>") with a measure from the
 * step before, so a browser profile shows the same split.
 *
 * Steps, in order (absent ones are skipped): "result" (the worker's answer handled on the page),
 * "cleanup" (clean-up of the joints), "viewer" (viewer.setMotion: bone solve and body), "page"
 * (label, downloads, URL, latency panel), "drawn" (the next animation frame's draw calls done).
 */

export type PathStep = 'result' | 'cleanup' | 'viewer' | 'page' | 'drawn';

export interface ScreenPath {
  /** Control changed (request posted) -> first frame of the new motion drawn, ms. */
  readonly totalMs: number;
  /** Inside the worker (its own total for this request). */
  readonly workerMs: number;
  /** Posting, the worker's queue and the answer's delivery: request -> answer handled, minus workerMs. */
  readonly messagingMs: number;
  /** Page steps after the answer, ms each ("result" -> "cleanup" is the clean-up, and so on). */
  readonly steps: Readonly<Partial<Record<Exclude<PathStep, 'result'>, number>>>;
  /** From "page" to the start of the animation frame that drew it: waiting for the display's next frame. */
  readonly frameWaitMs: number;
  /** That frame's own main-thread time (pose, draw calls, listeners). */
  readonly frameMs: number;
}

export interface PathTrace {
  at(step: PathStep): void;
  /** The step of the frame that drew the motion: its start (rAF callback) and end. */
  drawn(frameStart: number, frameEnd: number): void;
  finish(workerMs: number): ScreenPath | null;
}

export function startPath(start = performance.now()): PathTrace {
  const times = new Map<PathStep, number>();
  let frameStart = Number.NaN;
  let last = 'request';
  let lastAt = start;
  mark('request', start);
  const record = (step: PathStep, t: number) => {
    times.set(step, t);
    mark(step, t);
    measure(`${last}->${step}`, lastAt, t);
    last = step;
    lastAt = t;
  };
  return {
    at: (step) => record(step, performance.now()),
    drawn(begin, end) {
      frameStart = begin;
      record('drawn', end);
    },
    finish(workerMs) {
      const result = times.get('result');
      const drawnAt = times.get('drawn');
      const page = times.get('page');
      if (result === undefined || drawnAt === undefined || page === undefined) return null;
      const steps: Partial<Record<Exclude<PathStep, 'result'>, number>> = {};
      let before = result;
      for (const step of ['cleanup', 'viewer', 'page'] as const) {
        const t = times.get(step);
        if (t === undefined) continue;
        steps[step] = t - before;
        before = t;
      }
      steps.drawn = drawnAt - page;
      return {
        totalMs: drawnAt - start,
        workerMs,
        messagingMs: result - start - workerMs,
        steps,
        frameWaitMs: Math.max(0, frameStart - page),
        frameMs: drawnAt - frameStart,
      };
    },
  };
}

function mark(step: string, t: number): void {
  try {
    performance.clearMarks(`mlct:${step}`);
    performance.mark(`mlct:${step}`, { startTime: t });
  } catch {
    // marks are for profiles only; a browser without the options form still runs
  }
}

function measure(name: string, from: number, to: number): void {
  try {
    performance.clearMeasures(`mlct:${name}`);
    performance.measure(`mlct:${name}`, { start: from, end: to });
  } catch {
    // as above
  }
}
