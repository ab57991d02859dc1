#!/usr/bin/env node
/**
 * `npm start`: install the npm packages when they are missing or stale (the demo needs no Python),
 * build the site and serve it locally with the COOP/COEP headers that enable multi-threaded WASM.
 * Port: `PORT=8080 npm start` or `npm start -- --port 8080`.
 */
import { spawnSync, spawn } from 'node:child_process';
import { join } from 'node:path';
import { ensureNodeModules, modelsProblem, REPO } from './lib/harness.mjs';

const args = process.argv.slice(2);
const flag = args.indexOf('--port');
const port = flag >= 0 ? args[flag + 1] : (process.env.PORT ?? '4173');
if (!/^\d+$/.test(port ?? '')) {
  console.error(`port must be a number, got "${port}" (use --port 8080 or PORT=8080)`);
  process.exit(2);
}
const setupProblem = ensureNodeModules();
if (setupProblem) {
  console.error(`npm start: error: ${setupProblem}`);
  process.exit(1);
}
const missing = modelsProblem();
if (missing) console.warn(`warning: ${missing}; the page will say the models are missing.`);

const vite = join(REPO, 'node_modules/vite/bin/vite.js');
const build = spawnSync(process.execPath, [vite, 'build'], { cwd: REPO, stdio: 'inherit' });
if (build.status !== 0) process.exit(build.status ?? 1);
console.log(`\nServing web/dist on http://localhost:${port}/ (cross-origin isolated). Ctrl+C stops.`);
const server = spawn(process.execPath, [vite, 'preview', '--port', port, '--strictPort'], { cwd: REPO, stdio: 'inherit', env: { ...process.env, PORT: port } });
for (const signal of ['SIGINT', 'SIGTERM']) process.on(signal, () => server.kill(signal));
server.on('exit', (code) => process.exit(code ?? 0));
