/**
 * The decisions `npm test` and `npm start` make while setting up: when to reinstall, which
 * interpreter to use, whether Chromium can be installed, what is said when it cannot.
 */
import { spawnSync } from 'node:child_process';
import { chmodSync, mkdirSync, mkdtempSync, rmSync, writeFileSync } from 'node:fs';
import { tmpdir } from 'node:os';
import { join } from 'node:path';
import { afterEach, beforeEach, describe, expect, it, vi } from 'vitest';
import {
  BLENDER_ENV,
  chromiumPlan,
  DEFAULT_CHROMIUM,
  findChromium,
  formatDuration,
  installNeeded,
  nodeModulesState,
  pickPython,
  PYTHON_ENV,
  pythonVersion,
  setupStep,
  stampOf,
  which,
  type PythonVersion,
} from '../../scripts/lib/harness.mjs';

let scratch: string;
beforeEach(() => {
  scratch = mkdtempSync(join(tmpdir(), 'mlct-harness-'));
});
afterEach(() => {
  rmSync(scratch, { recursive: true, force: true });
});

function executable(path: string): string {
  writeFileSync(path, '#!/bin/sh\nexit 0\n');
  chmodSync(path, 0o755);
  return path;
}

describe('install stamp', () => {
  it('asks for a first install, then nothing, then a reinstall when pyproject.toml changes', () => {
    const stampFile = join(scratch, '.mlct-install-stamp');
    const installed = stampOf(['-e', '.[dev]', 'dependencies = ["torch>=2.3"]\n']);
    expect(installNeeded(stampFile, installed)).toBe('first install');
    writeFileSync(stampFile, `${installed}\n`);
    expect(installNeeded(stampFile, installed)).toBeNull();
    const pulled = stampOf(['-e', '.[dev]', 'dependencies = ["torch>=2.3", "pygltflib>=1.16"]\n']);
    expect(installNeeded(stampFile, pulled)).toBe('changed');
  });

  it('is a sha256 that depends on every input and on where each one ends', () => {
    expect(stampOf(['bpy==5.0.1'])).toMatch(/^[0-9a-f]{64}$/);
    expect(stampOf(['bpy==5.0.1'])).toBe(stampOf(['bpy==5.0.1']));
    expect(stampOf(['bpy==5.0.1'])).not.toBe(stampOf(['bpy==5.0.2']));
    expect(stampOf(['ab', 'c'])).not.toBe(stampOf(['a', 'bc']));
  });

  it('of the project environment covers pyproject.toml, so a pull that changes it reinstalls', () => {
    const [pyproject] = PYTHON_ENV.inputs();
    expect(pyproject).toContain('[project.optional-dependencies]');
    expect(BLENDER_ENV.packages).toEqual(['bpy==5.0.1']);
  });
});

describe('choice of interpreter', () => {
  const machine: Record<string, PythonVersion | null> = {
    python3: [3, 10],
    'python3.11': [3, 11],
    'python3.12': [3, 12],
    'python3.13': null,
  };
  const versionOf = (command: string) => machine[command] ?? null;

  it('takes the first candidate new enough for .venv/, past an old python3', () => {
    expect(pickPython(PYTHON_ENV.candidates, PYTHON_ENV.accepts, versionOf)).toEqual({ command: 'python3.11', version: [3, 11] });
    expect(pickPython(['python3.13', 'python3.12'], PYTHON_ENV.accepts, versionOf)).toEqual({ command: 'python3.12', version: [3, 12] });
  });

  it('takes only 3.11 for bpy, and nothing when there is none', () => {
    expect(pickPython(BLENDER_ENV.candidates, BLENDER_ENV.accepts, versionOf)?.command).toBe('python3.11');
    expect(pickPython(['python3', 'python3.12', 'python3.13'], BLENDER_ENV.accepts, versionOf)).toBeNull();
    expect(PYTHON_ENV.accepts([4, 0])).toBe(false);
  });

  it('reads the version an interpreter reports, and null for one that does not run', () => {
    const printed = spawnSync('python3', ['--version'], { encoding: 'utf8' }).stdout;
    const [, major, minor] = /Python (\d+)\.(\d+)/.exec(printed) ?? [];
    expect(pythonVersion('python3')).toEqual([Number(major), Number(minor)]);
    expect(pythonVersion(join(scratch, 'no-such-python'))).toBeNull();
    // An executable that is not Python (a pyenv shim for a missing version behaves alike)
    expect(pythonVersion(executable(join(scratch, 'python3.99')))).toBeNull();
  });
});

describe('Chromium', () => {
  it('is installed with apt-get only as root with apt-get', () => {
    expect(chromiumPlan({ found: null, override: undefined, isRoot: true, hasApt: true })).toEqual({ action: 'apt' });
    expect(chromiumPlan({ found: '/usr/bin/chromium', override: undefined, isRoot: true, hasApt: true })).toEqual({ action: 'use', path: '/usr/bin/chromium' });
  });

  it('names the one command to run when it cannot be installed', () => {
    expect(chromiumPlan({ found: null, override: undefined, isRoot: false, hasApt: true })).toEqual({
      action: 'fail',
      problem: `chromium not found (${DEFAULT_CHROMIUM}, PATH): run \`sudo apt-get update && sudo apt-get install -y chromium\`, or set CHROMIUM_PATH`,
    });
    expect(chromiumPlan({ found: null, override: undefined, isRoot: true, hasApt: false })).toEqual({
      action: 'fail',
      problem: `chromium not found (${DEFAULT_CHROMIUM}, PATH) and there is no apt-get: install Chromium with the system's package manager, or set CHROMIUM_PATH to its binary`,
    });
  });

  it('leaves a wrong CHROMIUM_PATH to the user rather than installing another browser', () => {
    expect(chromiumPlan({ found: null, override: '/opt/chrome', isRoot: true, hasApt: true })).toEqual({
      action: 'fail',
      problem: 'CHROMIUM_PATH=/opt/chrome is not an executable file: point it at Chromium or unset it',
    });
  });

  it('is found at CHROMIUM_PATH, else the default path, else on PATH, and only as an executable file', () => {
    const bin = join(scratch, 'bin');
    mkdirSync(bin);
    const absent = join(scratch, 'absent/chromium');
    expect(findChromium({ PATH: bin }, absent)).toBeNull();
    writeFileSync(join(bin, 'chromium'), 'not executable');
    expect(findChromium({ PATH: bin }, absent)).toBeNull();
    const onPath = executable(join(bin, 'chromium'));
    expect(findChromium({ PATH: `/nonexistent:${bin}` }, absent)).toBe(onPath);
    const atDefault = executable(join(scratch, 'default-chromium'));
    expect(findChromium({ PATH: bin }, atDefault)).toBe(atDefault);
    expect(findChromium({ PATH: bin, CHROMIUM_PATH: absent }, atDefault)).toBeNull();
    expect(findChromium({ PATH: bin, CHROMIUM_PATH: onPath }, atDefault)).toBe(onPath);
    expect(which('chromium', bin)).toBe(onPath);
    expect(which('chromium', '')).toBeNull();
  });
});

describe('node_modules', () => {
  function project(dependencies: Record<string, string>): string {
    writeFileSync(join(scratch, 'package.json'), JSON.stringify({ name: 'p', version: '1.0.0', dependencies }));
    return scratch;
  }

  it('is missing without the folder, stale when npm ls finds a dependency absent, else ok', () => {
    expect(nodeModulesState(project({}))).toBe('missing');
    mkdirSync(join(scratch, 'node_modules'));
    expect(nodeModulesState(project({}))).toBe('ok');
    expect(nodeModulesState(project({ 'left-pad': '^1.3.0' }))).toBe('stale');
    mkdirSync(join(scratch, 'node_modules/left-pad'));
    writeFileSync(join(scratch, 'node_modules/left-pad/package.json'), JSON.stringify({ name: 'left-pad', version: '1.3.0' }));
    expect(nodeModulesState(project({ 'left-pad': '^1.3.0' }))).toBe('ok');
    expect(nodeModulesState(project({ 'left-pad': '^2.0.0' }))).toBe('stale');
  });
});

describe('set-up step', () => {
  it('announces itself on one line and says how long it took on the next', () => {
    const lines: string[] = [];
    const log = vi.spyOn(console, 'log').mockImplementation((line: string) => void lines.push(line));
    try {
      expect(setupStep('npm ci', 'node_modules/ is missing', () => null)).toBeNull();
      expect(setupStep('apt-get install chromium', 'no chromium', () => 'apt-get failed')).toBe('apt-get failed');
    } finally {
      log.mockRestore();
    }
    expect(lines).toHaveLength(4);
    expect(lines[0]).toBe('setup: npm ci (node_modules/ is missing)');
    expect(lines[1]).toMatch(/^setup: npm ci: done in \d+\.\d s$/);
    expect(lines[3]).toMatch(/^setup: apt-get install chromium: FAILED in \d+\.\d s$/);
  });

  it('times in seconds under a minute and in minutes above', () => {
    expect(formatDuration(12_345)).toBe('12.3 s');
    expect(formatDuration(125_400)).toBe('2 min 05 s');
    expect(formatDuration(600_000)).toBe('10 min 00 s');
  });
});
