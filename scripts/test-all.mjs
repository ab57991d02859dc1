#!/usr/bin/env node
/**
 * `npm test`: set up what is missing, then every test of every language, in order, then one
 * summary line "N passed, N failed, N skipped". Exits non-zero if any part fails or cannot run.
 *   0. set-up, each step announced and timed: node_modules/ (npm ci), .venv/ (Python 3.11+,
 *      pip install -e .[dev], again when pyproject.toml changes), Chromium (apt-get, as root),
 *      .venv-blender/ (Python 3.11, bpy)
 *   1. pytest (tests/python) with .venv/bin/python
 *   2. TypeScript type check (strict), web and test configs
 *   3. Vitest unit tests (tests/web)
 *   4. Browser end-to-end test (tests/e2e): vite build + Chromium
 *   5. Blender import test (tests/blender) with .venv-blender/bin/python
 * A set-up step that cannot be done fails the parts that need it, with the command that fixes it.
 */
import { spawnSync } from 'node:child_process';
import { existsSync, mkdtempSync, readFileSync, rmSync } from 'node:fs';
import { tmpdir } from 'node:os';
import { join } from 'node:path';
import {
  BLENDER_ENV,
  ensureChromium,
  ensureNodeModules,
  ensurePythonEnv,
  formatDuration,
  PYTHON_ENV,
  REPO,
} from './lib/harness.mjs';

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

function pytest(setupProblem) {
  section('pytest (tests/python)');
  if (setupProblem) return fail('pytest', setupProblem);
  const python = join(REPO, PYTHON_ENV.dir, 'bin/python');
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

function vitest(part, configArgs, env = {}) {
  const report = join(scratch, `${part}.json`);
  const vitestBin = join(REPO, 'node_modules/vitest/vitest.mjs');
  const result = run(process.execPath, [nodeCompat, vitestBin, 'run', ...configArgs, '--reporter=default', '--reporter=json', `--outputFile.json=${report}`], env);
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

function e2e(setupProblem) {
  section('browser end-to-end (tests/e2e)');
  if (setupProblem) return fail('e2e', setupProblem);
  vitest('e2e', ['--config', 'tests/e2e/vitest.config.ts']);
}

function blender(setupProblem) {
  section('Blender import (tests/blender)');
  const config = 'tests/blender/vitest.config.ts';
  if (!existsSync(join(REPO, config))) return fail('blender', `${config} is missing: the Blender import test cannot run without it (git checkout -- tests/blender)`);
  if (setupProblem) return fail('blender', setupProblem);
  vitest('blender', ['--config', config], { MLCT_BLENDER_PYTHON: join(REPO, BLENDER_ENV.dir, 'bin/python') });
}

/** Each step's problem or null; the later steps run even when one fails, so one run names every fix. */
function setUp() {
  section('set-up');
  const start = performance.now();
  const problems = {
    node: ensureNodeModules(),
    python: ensurePythonEnv(PYTHON_ENV),
    chromium: ensureChromium(),
    blender: ensurePythonEnv(BLENDER_ENV),
  };
  const took = formatDuration(performance.now() - start);
  console.log(`set-up checked in ${took}${Object.values(problems).some(Boolean) ? ', with problems (named in their parts)' : ''}`);
  return problems;
}

try {
  const setup = setUp();
  pytest(setup.python);
  if (setup.node) {
    fail('setup', setup.node);
  } else {
    typecheck();
    section('Vitest (tests/web)');
    vitest('vitest', ['--config', 'vitest.config.ts']);
    e2e(setup.chromium);
    blender(setup.blender);
  }
} finally {
  rmSync(scratch, { recursive: true, force: true });
}

if (problems.length) console.error(`\nProblems:\n- ${problems.join('\n- ')}`);
const skipped = totals.skipped ? `, ${totals.skipped} skipped` : '';
console.log(`\n${totals.passed} passed, ${totals.failed} failed${skipped}`);
process.exit(totals.failed > 0 || problems.length > 0 ? 1 : 0);
