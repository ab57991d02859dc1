/**
 * web/src/runtime/remote.ts: the session helper's message protocol, host and client joined
 * by a real MessageChannel, with a fake runtime and fake downloads (no ORT, no network).
 */
import { afterEach, describe, expect, it } from 'vitest';
import { AssetError, type AssetSpec, type DownloadPolicy, type LoadedAsset, type LoadOptions } from '../../web/src/assets';
import { RemoteRuntime, serveSessions, type HostDeps, type MessageEnd } from '../../web/src/runtime/remote';
import type { ModelSession, Runtime, RuntimeOptions, TensorData } from '../../web/src/runtime/session';

const SPEC: AssetSpec = { file: 'text_encoder.int8.onnx', bytes: 4, sha256: 'ab'.repeat(32) };
const OPTIONS: RuntimeOptions = { backend: 'wasm', threads: 1 };
const INFO = { backend: 'wasm', threads: 1, crossOriginIsolated: false, ortVersion: 'test', notices: [] } as const;

const open: MessagePort[] = [];
afterEach(() => {
  for (const port of open.splice(0)) port.close();
});

interface Fake {
  created: { name: string; bytes: Uint8Array; fixed: Readonly<Record<string, number>> }[];
  runs: Readonly<Record<string, TensorData>>[];
  released: number;
  options: RuntimeOptions[];
  policies: (DownloadPolicy | undefined)[];
}

function fakeRuntime(fake: Fake): Runtime {
  return {
    info: INFO,
    async createSession(name, bytes, fixed = {}) {
      fake.created.push({ name, bytes, fixed });
      const session: ModelSession = {
        inputNames: ['input_ids'],
        outputNames: ['embedding'],
        async run(feeds) {
          fake.runs.push(feeds);
          const ids = feeds.input_ids?.data as BigInt64Array;
          return { embedding: Float32Array.from(ids, (v) => Number(v) * 2) };
        },
        async release() {
          fake.released++;
        },
      };
      return session;
    },
  };
}

/** Host and client over a MessageChannel; `deps` overrides the fakes. */
function connect(deps: Partial<HostDeps> = {}) {
  const fake: Fake = { created: [], runs: [], released: 0, options: [], policies: [] };
  const { port1, port2 } = new MessageChannel();
  open.push(port1, port2);
  serveSessions(port2 as unknown as MessageEnd, {
    startRuntime: async (options) => {
      fake.options.push(options);
      return fakeRuntime(fake);
    },
    loadAsset: async (_baseUrl: string, spec: AssetSpec, options: LoadOptions): Promise<LoadedAsset> => {
      fake.policies.push(options.policy);
      options.onStage?.(spec.file, 'retrying', 'try 2 of 3 (no data for 15 s)');
      options.onProgress?.(spec.file, 2, spec.bytes);
      options.onProgress?.(spec.file, spec.bytes, spec.bytes);
      options.onStage?.(spec.file, 'checking');
      return { bytes: new Uint8Array([1, 2, 3, 4]), fromCache: false, hashMs: 0.5 };
    },
    ...deps,
  });
  const client = new RemoteRuntime(port1 as unknown as MessageEnd, OPTIONS);
  return { fake, client };
}

describe('session helper protocol (runtime/remote.ts)', () => {
  it('starts the runtime with the given options, loads a file, builds and runs its session', async () => {
    const { fake, client } = connect();
    const progress: [string, number, number][] = [];
    const stages: [string, string, string | undefined][] = [];
    const session = await client.loadSession('http://x/models/', SPEC, { batch: 1 }, {
      onProgress: (...p) => void progress.push(p),
      onStage: (file, stage, note) => void stages.push([file, stage, note]),
      policy: { stallMs: 2000, attempts: 2 },
    });
    expect((await client.ready).info).toEqual(INFO);
    expect(fake.options).toEqual([OPTIONS]);
    expect(fake.created).toHaveLength(1);
    expect(fake.created[0]?.name).toBe(SPEC.file);
    expect(Array.from(fake.created[0]?.bytes ?? [])).toEqual([1, 2, 3, 4]);
    expect(fake.created[0]?.fixed).toEqual({ batch: 1 });
    expect(progress).toEqual([[SPEC.file, 2, 4], [SPEC.file, 4, 4]]);
    expect(stages).toEqual([[SPEC.file, 'retrying', 'try 2 of 3 (no data for 15 s)'], [SPEC.file, 'checking', undefined], [SPEC.file, 'building', undefined]]);
    expect(fake.policies).toEqual([{ stallMs: 2000, attempts: 2 }]);
    expect(session.inputNames).toEqual(['input_ids']);
    expect(session.outputNames).toEqual(['embedding']);
    expect(session.fromCache).toBe(false);
    expect(session.hashMs).toBe(0.5);
    expect(session.sessionMs).toBeGreaterThanOrEqual(0);
    const out = await session.run({ input_ids: { data: BigInt64Array.from([1n, 5n]), dims: [1, 2] } });
    expect(out.embedding).toBeInstanceOf(Float32Array);
    expect(Array.from(out.embedding ?? [])).toEqual([2, 10]);
    expect(fake.runs[0]?.input_ids?.dims).toEqual([1, 2]);
  });

  it('answers overlapping runs each with its own result', async () => {
    const { client } = connect();
    const session = await client.loadSession('http://x/models/', SPEC);
    const feeds = (n: bigint) => ({ input_ids: { data: BigInt64Array.from([n]), dims: [1, 1] } });
    const outs = await Promise.all([1n, 2n, 3n].map((n) => session.run(feeds(n))));
    expect(outs.map((o) => o.embedding?.[0])).toEqual([2, 4, 6]);
  });

  it('rebuilds a bad file as the same AssetError, naming the file', async () => {
    const { client } = connect({
      loadAsset: async (_url, spec) => {
        throw new AssetError(spec.file, 'checksum', 'sha256 00 does not match the manifest');
      },
    });
    const error = await client.loadSession('http://x/models/', SPEC).catch((e: unknown) => e);
    expect(error).toBeInstanceOf(AssetError);
    expect((error as AssetError).file).toBe(SPEC.file);
    expect((error as AssetError).fault).toBe('checksum');
    expect((error as AssetError).message).toBe(`${SPEC.file}: sha256 00 does not match the manifest`);
  });

  it('rejects with a plain error when ORT cannot build the session', async () => {
    const { client } = connect({
      startRuntime: async () => ({
        info: INFO,
        createSession: async (name) => {
          throw new Error(`${name}: onnxruntime could not load the model (bad graph)`);
        },
      }),
    });
    const error = await client.loadSession('http://x/models/', SPEC).catch((e: unknown) => e);
    expect(error).not.toBeInstanceOf(AssetError);
    expect((error as Error).message).toMatch(/could not load the model \(bad graph\)/);
  });

  it('fails every call once the helper runtime cannot start', async () => {
    const { client } = connect({
      startRuntime: async () => {
        throw new Error('no wasm');
      },
    });
    await expect(client.ready).rejects.toThrow(/did not start \(no wasm\)/);
    await expect(client.loadSession('http://x/models/', SPEC)).rejects.toThrow();
  });

  it('fail() rejects what is pending and everything after', async () => {
    // A host that never answers, like a helper whose script did not load.
    const { port1, port2 } = new MessageChannel();
    open.push(port1, port2);
    const client = new RemoteRuntime(port1 as unknown as MessageEnd, OPTIONS);
    const pending = client.loadSession('http://x/models/', SPEC);
    client.fail(new Error('session helper worker failed: boom'));
    await expect(pending).rejects.toThrow(/boom/);
    await expect(client.ready).rejects.toThrow(/boom/);
    await expect(client.loadSession('http://x/models/', SPEC)).rejects.toThrow(/boom/);
  });

  it('releases a session; a run after that fails', async () => {
    const { fake, client } = connect();
    const session = await client.loadSession('http://x/models/', SPEC);
    await session.release();
    expect(fake.released).toBe(1);
    await expect(session.run({ input_ids: { data: BigInt64Array.from([1n]), dims: [1, 1] } })).rejects.toThrow(/no session/);
  });
});
