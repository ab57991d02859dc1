/**
 * Runs submitted jobs one at a time where only the newest matters. A job
 * submitted while another runs supersedes it: the running job stops at its
 * next checkpoint, and jobs that never started are dropped. Every job is
 * reported exactly once, as finished (by `run`) or as superseded.
 */
export class SupersededError extends Error {
  constructor() {
    super('superseded by a newer request');
    this.name = 'SupersededError';
  }
}

export type Checkpoint = () => Promise<void>;

export interface LatestOnlyQueue<J> {
  submit(job: J): void;
}

/** A macrotask boundary, so queued messages get delivered (setTimeout would clamp to 4 ms; a port does not). */
export function yieldToEventLoop(): Promise<void> {
  return new Promise((resolve) => {
    const channel = new MessageChannel();
    channel.port1.onmessage = () => {
      channel.port1.close();
      resolve();
    };
    channel.port2.postMessage(null);
  });
}

/**
 * `run` does the work and must await `checkpoint` between steps; a checkpoint
 * throws SupersededError once a newer job exists. Other errors go to `onError`.
 *
 * Without `isStale` a checkpoint yields to the event loop so that newer
 * requests can arrive (about 0.1-2 ms each on a loaded machine). With it (a
 * read of shared memory the sender updates, see client.ts) a checkpoint costs
 * nothing and newer requests are picked up when the stale job has stopped.
 */
export function createLatestOnlyQueue<J>(
  run: (job: J, checkpoint: Checkpoint) => Promise<void>,
  onSuperseded: (job: J) => void,
  onError: (job: J, error: unknown) => void,
  isStale?: (job: J) => boolean,
): LatestOnlyQueue<J> {
  let pending: J | null = null;
  let draining = false;
  let current: J | null = null;
  const checkpoint: Checkpoint = async () => {
    if (isStale && current !== null) {
      if (isStale(current)) throw new SupersededError();
      return;
    }
    await yieldToEventLoop();
    if (pending !== null) throw new SupersededError();
  };
  const drain = async () => {
    draining = true;
    while (pending !== null) {
      const job: J = pending;
      pending = null;
      current = job;
      try {
        await run(job, checkpoint);
      } catch (error) {
        if (error instanceof SupersededError) onSuperseded(job);
        else onError(job, error);
      }
    }
    current = null;
    draining = false;
  };
  return {
    submit(job) {
      if (pending !== null) onSuperseded(pending);
      pending = job;
      if (!draining) void drain();
    },
  };
}
