// The TypeScript planner's speed for `mlct bench plan`: web/src/text/plan.ts transpiled by the
// project's TypeScript, run in Node's V8 (the engine of Chromium) on the prompts given.
// node scripts/bench-plan.mjs LEXICON.json PROMPTS.json -> {"ms_mean", "ms_p95", "ms_max", "lexicon_ms", "prompts"} on stdout
import { mkdtempSync, readFileSync, rmSync, writeFileSync } from 'node:fs';
import { tmpdir } from 'node:os';
import { join, resolve } from 'node:path';
import { pathToFileURL } from 'node:url';
import ts from 'typescript';

const [lexiconPath, promptsPath] = process.argv.slice(2);
if (!lexiconPath || !promptsPath) {
  console.error('usage: node scripts/bench-plan.mjs LEXICON.json PROMPTS.json');
  process.exit(2);
}
const source = readFileSync(resolve(import.meta.dirname, '../web/src/text/plan.ts'), 'utf8');
const js = ts.transpileModule(source, { compilerOptions: { module: ts.ModuleKind.ESNext, target: ts.ScriptTarget.ES2022 } }).outputText;
const dir = mkdtempSync(join(tmpdir(), 'bench-plan-'));
try {
  writeFileSync(join(dir, 'plan.mjs'), js);
  const { lexiconOf, plan } = await import(pathToFileURL(join(dir, 'plan.mjs')).href);
  const text = readFileSync(lexiconPath, 'utf8');
  const l0 = performance.now();
  const lexicon = lexiconOf(JSON.parse(text)); // once a page: parse and decode
  const lexiconMs = performance.now() - l0;
  const prompts = JSON.parse(readFileSync(promptsPath, 'utf8'));
  for (const p of prompts) plan(p, lexicon); // warm-up: the JIT, as a page that has planned before
  const times = prompts.map((p) => {
    const t0 = performance.now();
    plan(p, lexicon);
    return performance.now() - t0;
  });
  const sorted = [...times].sort((a, b) => a - b);
  const round = (x) => Math.round(x * 1000) / 1000;
  console.log(JSON.stringify({
    ms_mean: round(times.reduce((s, t) => s + t, 0) / times.length),
    ms_p95: round(sorted[Math.floor(0.95 * (sorted.length - 1))]),
    ms_max: round(sorted[sorted.length - 1]),
    lexicon_ms: round(lexiconMs),
    prompts: times.length,
    node: process.version,
  }));
} finally {
  rmSync(dir, { recursive: true, force: true });
}
