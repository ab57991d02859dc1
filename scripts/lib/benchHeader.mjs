/**
 * The shared header of every bench/NAME.{json,md} (python/mlct/eval/report.py `bench_header` writes
 * the same fields for the `mlct bench` front): the command that rewrites the file, and the commit,
 * date, machine and 1-minute load average of the measurement.
 */
import { spawnSync } from 'node:child_process';
import { cpus, loadavg } from 'node:os';
import { REPO } from './harness.mjs';

export function benchHeader(command) {
  const git = (args) => spawnSync('git', args, { cwd: REPO, encoding: 'utf8' }).stdout?.trim() ?? '';
  const commit = git(['rev-parse', 'HEAD']) || 'uncommitted';
  const dirty = git(['status', '--porcelain']) !== '';
  const cpu = (cpus()[0]?.model ?? 'unknown').trim();
  return {
    command,
    commit: commit + (dirty ? ' (+ uncommitted changes)' : ''),
    date: new Date().toISOString(),
    machine: `${cpu}, ${cpus().length} CPUs`,
    load: Math.round(loadavg()[0] * 100) / 100,
  };
}

/** The header as the first line of a bench .md file (report.py `header_markdown`). */
export function headerMarkdown(header) {
  return `> command \`${header.command}\` · commit ${header.commit} · date ${header.date} · machine ${header.machine} · load ${header.load ?? 'not recorded'}`;
}
