import { describe, expect, it } from 'vitest';
import { createLatestOnlyQueue } from '../../web/src/latestOnly';

/** A job of `steps` steps that records how far it got; `checkpoint` sits between steps as in the worker. */
function recorder() {
  const log: string[] = [];
  let settle: () => void = () => undefined;
  let outstanding = 0;
  const idle = new Promise<void>((resolve) => (settle = resolve));
  const done = () => {
    if (--outstanding === 0) settle();
  };
  const queue = createLatestOnlyQueue<{ id: number; steps: number }>(
    async (job, checkpoint) => {
      for (let step = 0; step < job.steps; step++) {
        await checkpoint();
        log.push(`${job.id}:step${step}`);
      }
      log.push(`${job.id}:done`);
      done();
    },
    (job) => {
      log.push(`${job.id}:superseded`);
      done();
    },
    (job, error) => {
      log.push(`${job.id}:error:${String(error)}`);
      done();
    },
  );
  return {
    log,
    idle,
    submit(id: number, steps: number) {
      outstanding++;
      queue.submit({ id, steps });
    },
  };
}

describe('latest-only queue (rapid slider moves)', () => {
  it('runs only the newest of a burst to completion and answers every job once', async () => {
    const r = recorder();
    for (let id = 1; id <= 5; id++) r.submit(id, 4);
    await r.idle;
    expect(r.log.filter((l) => l.endsWith(':done'))).toEqual(['5:done']);
    for (let id = 1; id <= 4; id++) expect(r.log.filter((l) => l.startsWith(`${id}:`) && l.endsWith('superseded'))).toHaveLength(1);
    // Jobs 2..4 were replaced before they started, so they never ran a step.
    expect(r.log.some((l) => /^[234]:step/.test(l))).toBe(false);
  });

  it('stops a running job at its next step when a newer one arrives', async () => {
    const log: string[] = [];
    let finished: () => void = () => undefined;
    const idle = new Promise<void>((resolve) => (finished = resolve));
    const queue = createLatestOnlyQueue<number>(
      async (job, checkpoint) => {
        for (let step = 0; step < 10; step++) {
          await checkpoint();
          log.push(`${job}:step${step}`);
          // A slider release lands while job 1 is between its steps 2 and 3.
          if (job === 1 && step === 2) queue.submit(2);
        }
        log.push(`${job}:done`);
        finished();
      },
      (job) => log.push(`${job}:superseded`),
      (job, error) => log.push(`${job}:error:${String(error)}`),
    );
    queue.submit(1);
    await idle;
    expect(log.filter((l) => l.startsWith('1:'))).toEqual(['1:step0', '1:step1', '1:step2', '1:superseded']);
    expect(log.at(-1)).toBe('2:done');
  });

  it('reports a failing job and keeps serving later ones', async () => {
    const log: string[] = [];
    const queue = createLatestOnlyQueue<number>(
      async (job) => {
        if (job === 1) throw new Error('boom');
        log.push(`${job}:done`);
      },
      (job) => log.push(`${job}:superseded`),
      (job, error) => log.push(`${job}:${(error as Error).message}`),
    );
    queue.submit(1);
    await new Promise((resolve) => setTimeout(resolve, 5));
    queue.submit(2);
    await new Promise((resolve) => setTimeout(resolve, 5));
    expect(log).toEqual(['1:boom', '2:done']);
  });
});

describe('latest-only queue with a shared latest-id (cross-origin isolated pages)', () => {
  it('stops a stale job at its next step without yielding, then runs the newest', async () => {
    const latest = new Int32Array(new SharedArrayBuffer(4));
    const log: string[] = [];
    let finished: () => void = () => undefined;
    const idle = new Promise<void>((resolve) => (finished = resolve));
    const queue = createLatestOnlyQueue<number>(
      async (job, checkpoint) => {
        for (let step = 0; step < 5; step++) {
          await checkpoint();
          log.push(`${job}:step${step}`);
          if (job === 1 && step === 1) {
            // The page stores the newer id first, then posts the request (client.ts).
            Atomics.store(latest, 0, 2);
            queueMicrotask(() => queue.submit(2));
          }
        }
        log.push(`${job}:done`);
        if (job === 2) finished();
      },
      (job) => log.push(`${job}:superseded`),
      (job, error) => log.push(`${job}:error:${String(error)}`),
      (job) => Atomics.load(latest, 0) !== job,
    );
    Atomics.store(latest, 0, 1);
    queue.submit(1);
    await idle;
    expect(log.filter((l) => l.startsWith('1:'))).toEqual(['1:step0', '1:step1', '1:superseded']);
    expect(log.at(-1)).toBe('2:done');
  });
});
