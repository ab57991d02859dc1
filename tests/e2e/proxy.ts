/**
 * A local HTTP proxy in front of `vite preview` that can starve one file, the way a slow or
 * dying connection does, or leave out headers, the way another server would: the page's own code sees real headers, real partial bodies and a
 * socket that stops sending (Playwright's route() can only answer with a whole body or none).
 * It listens on 127.0.0.1 only and ends every open response when closed.
 */
import { createServer, type IncomingMessage, type ServerResponse } from 'node:http';
import type { AddressInfo } from 'node:net';

export interface Starve {
  /** Sends this share of the body (0..1), then nothing more on this response. */
  readonly share: number;
  /** Bytes per second for the part that is sent (undefined: as fast as possible). */
  readonly bytesPerSecond?: number;
}

export interface StallProxy {
  readonly url: string;
  /** Every request that reached the proxy: path and Range header, in order. */
  readonly requests: { readonly path: string; readonly range: string | undefined }[];
  /** How to answer the n-th request (1-based) for a path containing `match`; null: normally. */
  plan: (path: string, nth: number) => Starve | null;
  /** Response headers (lower-case names) left out of every answer, e.g. a server without COOP/COEP. */
  dropHeaders: ReadonlySet<string>;
  close(): Promise<void>;
}

const CHUNK = 64 * 1024;
const pause = (ms: number) => new Promise((resolve) => setTimeout(resolve, ms));

export async function startStallProxy(upstream: string): Promise<StallProxy> {
  const open = new Set<ServerResponse>();
  const counts = new Map<string, number>();
  const proxy: StallProxy = {
    url: '',
    requests: [],
    plan: () => null,
    dropHeaders: new Set(),
    close: () =>
      new Promise((resolve) => {
        for (const response of open) response.destroy();
        server.close(() => resolve());
      }),
  };
  const forward = async (request: IncomingMessage, response: ServerResponse) => {
    const path = (request.url ?? '/').replace(/\?.*$/, '');
    const range = request.headers.range;
    proxy.requests.push({ path, range });
    const nth = (counts.get(path) ?? 0) + 1;
    counts.set(path, nth);
    const upstreamResponse = await fetch(new URL(request.url ?? '/', upstream), { headers: range ? { range } : {} });
    const headers: Record<string, string> = {};
    upstreamResponse.headers.forEach((value, key) => {
      if (key !== 'content-encoding' && key !== 'transfer-encoding' && key !== 'connection' && !proxy.dropHeaders.has(key)) headers[key] = value;
    });
    // Headers at once and the body as it comes, as a real server would.
    response.writeHead(upstreamResponse.status, headers);
    const starve = proxy.plan(path, nth);
    const length = Number(upstreamResponse.headers.get('content-length') ?? 0);
    const end = starve ? Math.floor(length * starve.share) : Infinity;
    if (starve) {
      open.add(response);
      response.on('close', () => open.delete(response));
    }
    const reader = (upstreamResponse.body as ReadableStream<Uint8Array>).getReader();
    for (let sent = 0; sent < end && !response.destroyed; ) {
      const { done, value } = await reader.read();
      if (done) return void response.end();
      for (let at = 0; at < value.length && sent < end; at += CHUNK) {
        const piece = value.subarray(at, Math.min(value.length, at + CHUNK, at + end - sent));
        response.write(piece);
        sent += piece.length;
        if (starve?.bytesPerSecond) await pause((1000 * piece.length) / starve.bytesPerSecond);
      }
    }
    await reader.cancel();
    // Then silence: the response stays open until the page gives up on it.
  };
  const server = createServer((request, response) => {
    forward(request, response).catch(() => response.destroy());
  });
  await new Promise<void>((resolve) => server.listen(0, '127.0.0.1', resolve));
  return Object.assign(proxy, { url: `http://127.0.0.1:${(server.address() as AddressInfo).port}/` });
}
