#!/usr/bin/env node
/**
 * `npm test`: every test of every language, in order, then one summary line
 * "N passed, N failed, N skipped". Exits non-zero if any part fails or cannot run.
 *   1. pytest (tests/python) with .venv/bin/python
 *   2. TypeScript type check (strict), web and test configs
 *   3. Vitest unit tests (tests/web)
 *   4. Browser end-to-end test (tests/e2e): vite build + Chromium
 * Missing pieces are set up (npm ci) or named with the command that fixes them.
 */
import { spawnSync } from 'node:child_process';
import { existsSync, mkdtempSync, readFileSync, rmSync } from 'node:fs';
import { tmpdir } from 'node:os';
import { join } from 'node:path';
import { chromiumProblem, REPO } from './lib/harness.mjs';

const totals = { passed: 0, failed: 0, skipped: 0 };
const problems = [];
const scratch = mkdtempSync(join(tmpdir(), 'mlct-test-'));
const nodeCompat = `--import=${join(REPO, 'scripts/node-compat.mjs')}`;

function run(command, args, env = {}) {
  console.log(`\n$ ${[command, ...args].join(' ')}`);
  const result = spawnSync(command, args, { cwd: REPO, stdio: 'inherit', env: { ...process.env, ...env } });
  if (result.error) return { status: -1, error: result.error };
  return { status: result.status ?? -1 };
}

function fail(part, message) {
  console.error(`\n[${part}] ${message}`);
  problems.push(`${part}: ${message}`);
  totals.failed += 1;
}

function section(title) {
  console.log(`\n=== ${title} ===`);
}

function ensureNodeModules() {
  if (existsSync(join(REPO, 'node_modules/vitest')) && existsSync(join(REPO, 'node_modules/vite'))) return true;
  section('npm ci (first run)');
  // onnxruntime-node's install step tries to fetch GPU add-ons; its CPU binaries ship in the package.
  const result = run('npm', ['ci'], { ONNXRUNTIME_NODE_INSTALL: 'skip' });
  if (result.status !== 0) {
    fail('setup', 'npm ci failed: run `ONNXRUNTIME_NODE_INSTALL=skip npm ci` and fix what it reports');
    return false;
  }
  return true;
}

function pytest() {
  section('pytest (tests/python)');
  const python = join(REPO, '.venv/bin/python');
  if (!existsSync(python)) {
    fail('pytest', 'no Python environment at .venv/: python3 -m venv .venv && .venv/bin/pip install -e .[dev]');
    return;
  }
  const junit = join(scratch, 'pytest.xml');
  const result = run(python, ['-m', 'pytest', `--junitxml=${junit}`]);
  if (result.status === 5) return console.log('pytest collected no tests');
  if (!existsSync(junit)) {
    fail('pytest', `pytest did not run (exit ${result.status}); is it installed? .venv/bin/pip install -e .[dev]`);
    return;
  }
  const xml = readFileSync(junit, 'utf8');
  const suite = /<testsuite\b([^>]*)>/.exec(xml)?.[1] ?? '';
  const count = (name) => Number(new RegExp(`\\b${name}="(\\d+)"`).exec(suite)?.[1] ?? 0);
  const tests = count('tests');
  const failed = count('failures') + count('errors');
  const skipped = count('skipped');
  totals.passed += tests - failed - skipped;
  totals.failed += failed;
  totals.skipped += skipped;
  if (failed > 0) problems.push(`pytest: ${failed} failed`);
  if (result.status !== 0 && failed === 0) fail('pytest', `exit ${result.status} without a failing test (collection error?)`);
}

function typecheck() {
  section('TypeScript strict type check');
  const tsc = join(REPO, 'node_modules/typescript/bin/tsc');
  for (const project of ['tsconfig.json', 'tsconfig.node.json']) {
    const result = run(process.execPath, [tsc, '-p', project]);
    if (result.status === 0) totals.passed += 1;
    else fail('tsc', `type errors in ${project}`);
  }
}

function vitest(part, configArgs) {
  const report = join(scratch, `${part}.json`);
  const vitestBin = join(REPO, 'node_modules/vitest/vitest.mjs');
  const result = run(process.execPath, [nodeCompat, vitestBin, 'run', ...configArgs, '--reporter=default', '--reporter=json', `--outputFile.json=${report}`]);
  if (!existsSync(report)) {
    fail(part, `vitest did not produce a report (exit ${result.status})`);
    return;
  }
  const json = JSON.parse(readFileSync(report, 'utf8'));
  totals.passed += json.numPassedTests;
  totals.failed += json.numFailedTests;
  totals.skipped += json.numPendingTests + json.numTodoTests;
  if (json.numFailedTests > 0) problems.push(`${part}: ${json.numFailedTests} failed`);
  // A file that fails to load counts no test; make sure that still fails the run.
  if (result.status !== 0 && json.numFailedTests === 0) fail(part, `vitest exited ${result.status} (a test file failed to load?)`);
}

function e2e() {
  section('browser end-to-end (tests/e2e)');
  const problem = chromiumProblem();
  if (problem) return fail('e2e', problem);
  vitest('e2e', ['--config', 'tests/e2e/vitest.config.ts']);
}

try {
  if (ensureNodeModules()) {
    pytest();
    typecheck();
    section('Vitest (tests/web)');
    vitest('vitest', ['--config', 'vitest.config.ts']);
    e2e();
  } else {
    pytest();
  }
} finally {
  rmSync(scratch, { recursive: true, force: true });
}

if (problems.length) console.error(`\nProblems:\n- ${problems.join('\n- ')}`);
const skipped = totals.skipped ? `, ${totals.skipped} skipped` : '';
console.log(`\n${totals.passed} passed, ${totals.failed} failed${skipped}`);
process.exit(totals.failed > 0 || problems.length > 0 ? 1 : 0);
