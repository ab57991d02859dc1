/** scripts/lib/startupTrace.mjs: a trace's busy time per thread group, on synthetic events. */
import { describe, expect, it } from 'vitest';
import { GROUPS, summariseTrace, unionLength } from '../../scripts/lib/startupTrace.mjs';

const meta = (pid: number, tid: number, name: string) => ({ ph: 'M', name: 'thread_name', pid, tid, args: { name } });
const proc = (pid: number, name: string) => ({ ph: 'M', name: 'process_name', pid, tid: 0, args: { name } });
const task = (pid: number, tid: number, name: string, ts: number, dur: number) => ({ ph: 'X', name, pid, tid, ts, dur });

describe('unionLength', () => {
  it('counts overlapping and nested intervals once', () => {
    expect(unionLength([])).toBe(0);
    expect(unionLength([[0, 10], [5, 15], [20, 30], [21, 22]])).toBe(25);
    expect(unionLength([[20, 30], [0, 10]])).toBe(20);
  });
});

describe('summariseTrace', () => {
  const events = [
    proc(1, 'Renderer'), proc(2, 'GPU Process'), proc(3, 'Browser'),
    meta(1, 10, 'CrRendererMain'), meta(1, 11, 'DedicatedWorker thread'), meta(1, 12, 'ThreadPoolForegroundWorker'),
    meta(1, 13, 'ThreadPoolForegroundWorker'), meta(2, 20, 'CrGpuMain'), meta(3, 30, 'CrBrowserMain'),
    // main thread: a task with a nested one, and one that runs past the window's end (clipped)
    task(1, 10, 'RunTask', 1000, 4000), task(1, 10, 'ThreadControllerImpl::RunTask', 2000, 1000), task(1, 10, 'RunTask', 9000, 5000),
    // the worker: lazy compilation inside its task; a task before the window (left out)
    task(1, 11, 'RunTask', 0, 500), task(1, 11, 'RunTask', 2000, 6000), task(1, 11, 'wasm.CompileLazy', 3000, 2000),
    // two pool threads tiering up at once: each counts for its thread, the union once for the kind
    task(1, 12, 'ThreadPool_RunTask', 1000, 3000), task(1, 12, 'wasm.TopTierCompilation', 1000, 3000),
    task(1, 13, 'ThreadPool_RunTask', 2000, 3000), task(1, 13, 'wasm.TopTierCompilation', 2000, 3000),
    task(2, 20, 'RunTask', 5000, 1000), task(3, 30, 'RunTask', 6000, 500),
  ];

  it('sums each thread group\'s busy time within the window and the WASM compilation kinds', () => {
    const s = summariseTrace(events, 1000, 9); // 1000 us + 9 ms = 10000 us
    expect(s.windowMs).toBe(9);
    const busy = Object.fromEntries(s.threads.map((t) => [t.group, t.busyMs]));
    expect(s.threads.map((t) => t.group)).toEqual(GROUPS);
    expect(busy[GROUPS[0]]).toBe(6);
    expect(busy[GROUPS[1]]).toBe(5);
    expect(busy[GROUPS[2]]).toBe(6);
    expect(busy[GROUPS[3]]).toBe(1);
    expect(busy[GROUPS[4]]).toBe(0.5);
    expect(busy[GROUPS[5]]).toBe(0);
    const wasm = Object.fromEntries(s.wasm.map((w) => [w.event, w.ms]));
    expect(wasm).toEqual({ 'wasm.CompileLazy': 2, 'wasm.TopTierCompilation': 4, 'wasm.ValidateFunctionsStreaming': 0 });
  });
});
