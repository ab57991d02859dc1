/**
 * Shared by `npm start`, `npm test`, the browser e2e test and the web benchmark.
 * Set-up: install what a fresh clone lacks (npm packages, the Python environments .venv/ and
 * .venv-blender/, Debian's Chromium), each step announced on one line and timed.
 * Harness: build the site, serve it with the cross-origin isolation headers (vite preview, free
 * port) and drive Chromium through playwright-core, so the browser dies with us.
 */
import { spawnSync } from 'node:child_process';
import { createHash } from 'node:crypto';
import { accessSync, constants, existsSync, readFileSync, rmSync, statSync, writeFileSync } from 'node:fs';
import { delimiter, dirname, join, resolve } from 'node:path';
import { fileURLToPath } from 'node:url';

export const REPO = resolve(dirname(fileURLToPath(import.meta.url)), '../..');
export const DIST = join(REPO, 'web/dist');
/** Same rule as vite.config.ts: the folder whose models/ the site ships. */
export const PUBLIC_DIR = resolve(process.env.MLCT_PUBLIC_DIR ?? join(REPO, 'public'));
export const DEFAULT_CHROMIUM = '/usr/bin/chromium';

/** Flags measured to work headless on this kind of machine (docs/TOOLCHAIN.md). */
export const CHROMIUM_ARGS = [
  '--no-sandbox',
  '--disable-gpu',
  '--enable-unsafe-swiftshader',
  '--disable-quic',
  '--no-first-run',
  '--disable-background-networking',
  '--disable-component-update',
  '--disable-sync',
];

/** Name of the file, inside an installed folder, holding the hash of what was installed. */
export const STAMP_FILE = '.mlct-install-stamp';

// ---------------------------------------------------------------- small pure helpers

/** "12.3 s" under a minute, "2 min 05 s" above. */
export function formatDuration(ms) {
  const seconds = ms / 1000;
  if (seconds < 60) return `${seconds.toFixed(1)} s`;
  const whole = Math.round(seconds);
  return `${Math.floor(whole / 60)} min ${String(whole % 60).padStart(2, '0')} s`;
}

/** sha256 of the inputs that decide what an install produces. */
export function stampOf(parts) {
  const hash = createHash('sha256');
  for (const part of parts) hash.update(`${part.length}:${part}`);
  return hash.digest('hex');
}

/** Null when the stamp file records `stamp`; else 'first install' or 'changed'. */
export function installNeeded(stampFile, stamp) {
  if (!existsSync(stampFile)) return 'first install';
  return readFileSync(stampFile, 'utf8').trim() === stamp ? null : 'changed';
}

/** The first candidate whose version `accepts` takes, as { command, version }, or null. */
export function pickPython(candidates, accepts, versionOf = pythonVersion) {
  for (const command of candidates) {
    const version = versionOf(command);
    if (version && accepts(version)) return { command, version };
  }
  return null;
}

/**
 * What to do about Chromium. `found` is its path or null; `override` is $CHROMIUM_PATH.
 * Returns { action: 'use', path }, { action: 'apt' } (install Debian's package), or { action: 'fail', problem }.
 */
export function chromiumPlan({ found, override, isRoot, hasApt }) {
  if (found) return { action: 'use', path: found };
  if (override) {
    return { action: 'fail', problem: `CHROMIUM_PATH=${override} is not an executable file: point it at Chromium or unset it` };
  }
  if (isRoot && hasApt) return { action: 'apt' };
  const where = `chromium not found (${DEFAULT_CHROMIUM}, PATH)`;
  if (!hasApt) {
    return { action: 'fail', problem: `${where} and there is no apt-get: install Chromium with the system's package manager, or set CHROMIUM_PATH to its binary` };
  }
  return { action: 'fail', problem: `${where}: run \`sudo apt-get update && sudo apt-get install -y chromium\`, or set CHROMIUM_PATH` };
}

// ---------------------------------------------------------------- the machine

function isExecutableFile(path) {
  try {
    accessSync(path, constants.X_OK);
    return statSync(path).isFile();
  } catch {
    return false;
  }
}

/** Full path of `name` on the search path, or null. */
export function which(name, searchPath = process.env.PATH ?? '') {
  for (const folder of searchPath.split(delimiter)) {
    if (folder && isExecutableFile(join(folder, name))) return join(folder, name);
  }
  return null;
}

/** $CHROMIUM_PATH when set (and only it), else /usr/bin/chromium, else `chromium` on PATH; null when none. */
export function findChromium(env = process.env, defaultPath = DEFAULT_CHROMIUM) {
  if (env.CHROMIUM_PATH) return isExecutableFile(env.CHROMIUM_PATH) ? env.CHROMIUM_PATH : null;
  if (isExecutableFile(defaultPath)) return defaultPath;
  return which('chromium', env.PATH ?? '');
}

export const CHROMIUM_PATH = findChromium() ?? process.env.CHROMIUM_PATH ?? DEFAULT_CHROMIUM;

/** [major, minor] of a Python interpreter, or null when it does not run. */
export function pythonVersion(command) {
  const result = spawnSync(command, ['-c', 'import sys; print(*sys.version_info[:2])'], {
    encoding: 'utf8',
    stdio: ['ignore', 'pipe', 'ignore'],
  });
  const match = result.status === 0 ? /^(\d+) (\d+)\s*$/.exec(result.stdout) : null;
  return match ? [Number(match[1]), Number(match[2])] : null;
}

/** 'missing' (no node_modules/), 'stale' (npm ls finds a package absent or of the wrong version) or 'ok'. */
export function nodeModulesState(project = REPO) {
  if (!existsSync(join(project, 'node_modules'))) return 'missing';
  const ls = spawnSync('npm', ['ls', '--depth=0', '--silent'], { cwd: project, stdio: 'ignore' });
  return ls.status === 0 ? 'ok' : 'stale';
}

const isRoot = () => process.getuid?.() === 0;
const hasApt = () => which('apt-get') !== null;
const canUseApt = () => isRoot() && hasApt();

function currentChromiumPlan() {
  return chromiumPlan({ found: findChromium(), override: process.env.CHROMIUM_PATH, isRoot: isRoot(), hasApt: hasApt() });
}

/**
 * Runs a command in the repository with no stdin (CI has none); true when it exits 0.
 * quiet drops its stdout, silent its stderr too.
 */
function exec(command, args, { env = {}, quiet = false, silent = false } = {}) {
  const result = spawnSync(command, args, {
    cwd: REPO,
    stdio: ['ignore', quiet || silent ? 'ignore' : 'inherit', silent ? 'ignore' : 'inherit'],
    env: { ...process.env, ...env },
  });
  return result.status === 0;
}

let aptListsFresh = false;
function aptInstall(packages) {
  const env = { DEBIAN_FRONTEND: 'noninteractive' };
  if (!aptListsFresh && !exec('apt-get', ['update', '-qq'], { env, quiet: true })) return false;
  aptListsFresh = true;
  return exec('apt-get', ['install', '-y', '-qq', ...packages], { env, quiet: true });
}

/** One set-up step: a line saying what and why, then one saying how long it took. Returns its problem or null. */
export function setupStep(title, reason, action) {
  console.log(`setup: ${title} (${reason})`);
  const start = performance.now();
  const problem = action();
  console.log(`setup: ${title}: ${problem ? 'FAILED' : 'done'} in ${formatDuration(performance.now() - start)}`);
  return problem;
}

// ---------------------------------------------------------------- set-up steps

/** npm ci when node_modules/ is missing or does not match package.json; null when it is in place. */
export function ensureNodeModules() {
  const state = nodeModulesState();
  if (state === 'ok') return null;
  const reason = state === 'missing' ? 'node_modules/ is missing' : 'node_modules/ does not match package.json';
  // onnxruntime-node's install step fetches GPU add-ons; its CPU binaries ship in the package.
  return setupStep('npm ci', reason, () =>
    exec('npm', ['ci', '--no-audit', '--no-fund'], { env: { ONNXRUNTIME_NODE_INSTALL: 'skip' } })
      ? null
      : 'npm ci failed (see above): run `ONNXRUNTIME_NODE_INSTALL=skip npm ci` and fix what it reports',
  );
}

/** Installs Debian's Chromium when it is missing and we may (root with apt-get); null when usable. */
export function ensureChromium() {
  const plan = currentChromiumPlan();
  if (plan.action === 'use') return null;
  if (plan.action === 'fail') return plan.problem;
  return setupStep('apt-get install chromium', `no chromium at ${DEFAULT_CHROMIUM} or on PATH`, () => {
    if (!aptInstall(['chromium'])) return 'apt-get install chromium failed (see above): run `apt-get update && apt-get install -y chromium`, or set CHROMIUM_PATH';
    return findChromium() ? null : `apt-get installed chromium but it is not at ${DEFAULT_CHROMIUM} nor on PATH: set CHROMIUM_PATH`;
  });
}

/** The project's environment: Python 3.11+, the package editable with its dev tools. */
export const PYTHON_ENV = {
  dir: '.venv',
  wants: 'Python 3.11 or newer',
  candidates: ['python3', 'python3.11', 'python3.12', 'python3.13'],
  accepts: ([major, minor]) => major === 3 && minor >= 11,
  packages: ['-e', '.[dev]'],
  inputs: () => [readFileSync(join(REPO, 'pyproject.toml'), 'utf8')],
  changed: 'pyproject.toml changed since the last install',
  check: null,
  libraries: [],
};

/** Blender as a Python module for the import test; bpy 5.0.1 is built for CPython 3.11 only. */
export const BLENDER_ENV = {
  dir: '.venv-blender',
  wants: 'Python 3.11 (bpy 5.0.1 is built for it alone)',
  candidates: ['python3.11', 'python3'],
  accepts: ([major, minor]) => major === 3 && minor === 11,
  packages: ['bpy==5.0.1'],
  inputs: () => [],
  changed: 'the bpy version changed since the last install',
  check: 'import bpy',
  // The shared libraries bpy's module links against (ldd), by their Debian package.
  libraries: ['libx11-6', 'libxrender1', 'libxfixes3', 'libxi6', 'libxkbcommon0', 'libxext6', 'libsm6', 'libice6', 'libgl1'],
};

/** Creates the environment's folder when absent and pip-installs its packages when its stamp is stale. */
export function ensurePythonEnv(spec) {
  const python = join(REPO, spec.dir, 'bin/python');
  const problem = existsSync(python) ? existingEnvProblem(spec, python) : createEnv(spec);
  if (problem) return problem;
  const stamp = stampOf([...spec.packages, ...spec.inputs()]);
  const stampFile = join(REPO, spec.dir, STAMP_FILE);
  const needed = installNeeded(stampFile, stamp);
  if (!needed) return null;
  const reason = needed === 'changed' ? spec.changed : 'first install';
  return setupStep(`${spec.dir}/: pip install ${spec.packages.join(' ')}`, reason, () => {
    if (!pip(python, spec.packages)) return `pip install into ${spec.dir}/ failed (see above): fix it and run npm test again`;
    const checkProblem = importProblem(spec, python);
    if (checkProblem) return checkProblem;
    writeFileSync(stampFile, `${stamp}\n`);
    return null;
  });
}

// --no-cache-dir: a cached copy of torch's 3 GB of wheels would double the disk this needs.
function pip(python, packages) {
  return exec(python, ['-m', 'pip', 'install', '--no-cache-dir', '--progress-bar', 'off', '-q', ...packages]);
}

function existingEnvProblem(spec, python) {
  const version = pythonVersion(python);
  if (!version) return `${spec.dir}/bin/python does not run (was its interpreter removed?): delete ${spec.dir}/ and run npm test again`;
  if (!spec.accepts(version)) return `${spec.dir}/ has Python ${version.join('.')} and needs ${spec.wants}: delete ${spec.dir}/ and run npm test again`;
  return null;
}

function createEnv(spec) {
  const picked = pickPython(spec.candidates, spec.accepts);
  if (!picked) {
    return `no ${spec.wants} found (tried ${spec.candidates.join(', ')}): install it (Debian: apt-get install -y python3.11 python3.11-venv) and run npm test again`;
  }
  const { command, version } = picked;
  return setupStep(`${spec.dir}/: ${command} -m venv ${spec.dir}`, `${spec.dir}/ is missing`, () => {
    const problem = ensurepipProblem(command, version) ?? venvProblem(spec, command);
    // A half-made folder would pass for an environment next time; it holds nothing else yet.
    if (problem) rmSync(join(REPO, spec.dir), { recursive: true, force: true });
    return problem;
  });
}

// Debian splits venv's pip bootstrap into its own package.
function ensurepipProblem(command, version) {
  if (exec(command, ['-c', 'import ensurepip'], { silent: true })) return null;
  const venvPackage = `python${version.join('.')}-venv`;
  if (canUseApt() && aptInstall([venvPackage])) return null;
  return `${command} cannot make a virtual environment (no ensurepip): run \`apt-get install -y ${venvPackage}\` and npm test again`;
}

function venvProblem(spec, command) {
  if (!exec(command, ['-m', 'venv', spec.dir])) return `${command} -m venv ${spec.dir} failed (see above)`;
  const python = join(REPO, spec.dir, 'bin/python');
  if (!exec(python, ['-m', 'pip', 'install', '--no-cache-dir', '-q', '--upgrade', 'pip'])) {
    return `upgrading pip in ${spec.dir}/ failed (see above): is PyPI reachable?`;
  }
  return null;
}

/** Runs the environment's import check; installs the libraries it needs (root with apt-get) when it fails. */
function importProblem(spec, python) {
  if (!spec.check || exec(python, ['-c', spec.check], { quiet: true })) return null;
  if (canUseApt() && aptInstall(spec.libraries) && exec(python, ['-c', spec.check])) return null;
  return `\`${spec.check}\` fails in ${spec.dir}/ (see above): run \`apt-get install -y ${spec.libraries.join(' ')}\` and npm test again`;
}

// ---------------------------------------------------------------- harness

/** Null when the exported models are in place, else what to run. */
export function modelsProblem() {
  const manifest = join(PUBLIC_DIR, 'models/manifest.json');
  return existsSync(manifest) ? null : `${manifest} is absent: run the export (mlct export) first`;
}

/** Null when Chromium is usable, else the exact fix. */
export function chromiumProblem() {
  const plan = currentChromiumPlan();
  if (plan.action === 'use') return null;
  if (plan.action === 'apt') return `chromium not found (${DEFAULT_CHROMIUM}, PATH): npm test installs it, or run \`apt-get install -y chromium\``;
  return plan.problem;
}

/** `vite build` of web/ into web/dist/ (public/models/ included). */
export async function buildSite() {
  const { build } = await import('vite');
  await build({ configFile: join(REPO, 'vite.config.ts'), logLevel: 'warn' });
}

/** Serves web/dist with COOP/COEP on a free port; returns { url, close }. */
export async function startPreview() {
  const { preview } = await import('vite');
  const server = await preview({
    configFile: join(REPO, 'vite.config.ts'),
    logLevel: 'warn',
    preview: { port: 0, strictPort: false, host: '127.0.0.1' },
  });
  const url = server.resolvedUrls?.local[0];
  if (!url) throw new Error('vite preview did not report a URL');
  return { url, close: () => server.close() };
}

/** Headless Chromium via playwright's launch (temporary profile, killed with the driver). */
export async function launchChromium() {
  const problem = chromiumProblem();
  if (problem) throw new Error(problem);
  const { chromium } = await import('playwright-core');
  return chromium.launch({ executablePath: findChromium() ?? CHROMIUM_PATH, headless: true, args: CHROMIUM_ARGS });
}
