/**
 * Motions on character rigs as Blender sees them. For each rig preset (Mixamo, UE5 Mannequin,
 * VRM 1.0, Unity humanoid) tests/blender/rig_cases.py writes a rig file with the preset's bones,
 * hierarchy, axes and units and a 4 s walk's proportions; `mlct generate --rig` writes the walk on
 * it as BVH and GLB, and as FBX (`--out walk.fbx`, through Blender); check_import.py imports each into Blender with the settings docs/EXPORTS.md
 * gives ("Your rig") and reports the bones, their parents and each driven bone's distance from our
 * joint times the leg-length ratio, per frame; each GLB also passes gltf-validator.
 */
import { spawnSync } from 'node:child_process';
import { mkdtempSync, readFileSync, rmSync } from 'node:fs';
import { createRequire } from 'node:module';
import { tmpdir } from 'node:os';
import { dirname, join, resolve } from 'node:path';
import { fileURLToPath } from 'node:url';
import { afterAll, beforeAll, describe, expect, it } from 'vitest';

const REPO = resolve(dirname(fileURLToPath(import.meta.url)), '../..');
const CLI = join(REPO, '.venv/bin/mlct');
const PYTHON = join(REPO, '.venv/bin/python');
const WALK = ['generate', 'a person walks forward', '--seconds', '4', '--seed', '0'];
const TOLERANCE_M = 0.02;

interface RigCase { name: string; preset: string; rig: string; file: string; joint_names: string[]; parents: Record<string, string | null> }
interface Report { name: string; error?: string; bones: string[]; parents: Record<string, string | null>; max_error_m: number; joint_max_error_m: Record<string, number> }

function run(command: string, args: string[], timeout: number): void {
  const result = spawnSync(command, args, { cwd: REPO, encoding: 'utf8', timeout });
  if (result.status !== 0) {
    throw new Error(`${command} ${args.join(' ')} failed (${result.error?.message ?? `exit ${result.status}`}):\n${(result.stderr ?? '').slice(-2000)}`);
  }
}

const scratch = mkdtempSync(join(tmpdir(), 'mlct-blender-rig-'));
const reports = new Map<string, Report>();
let cases: RigCase[] = [];

beforeAll(() => {
  const python = process.env.MLCT_BLENDER_PYTHON;
  if (!python) throw new Error('MLCT_BLENDER_PYTHON is not set: run with MLCT_BLENDER_PYTHON=.venv-blender/bin/python');
  run(CLI, [...WALK, '--out', join(scratch, 'walk.npy')], 60_000);
  run(PYTHON, [join(REPO, 'tests/blender/rig_cases.py'), '--joints', join(scratch, 'walk.npy'), '--out', scratch], 60_000);
  cases = (JSON.parse(readFileSync(join(scratch, 'cases.json'), 'utf8')) as { cases: RigCase[] }).cases;
  for (const rig of new Set(cases.map((c) => c.rig))) {
    const files = cases.filter((c) => c.rig === rig).map((c) => c.file);
    // The .fbx goes through Blender (MLCT_BLENDER_PYTHON), from the same GLB.
    run(CLI, [...WALK, '--rig', rig, ...files.flatMap((f) => ['--out', f])], 120_000);
  }
  const report = join(scratch, 'report.json');
  run(python, [join(REPO, 'tests/blender/check_import.py'), '--manifest', join(scratch, 'cases.json'), '--out', report], 170_000);
  for (const r of (JSON.parse(readFileSync(report, 'utf8')) as { cases: Report[] }).cases) reports.set(r.name, r);
});

afterAll(() => rmSync(scratch, { recursive: true, force: true }));

const NAMES = ['mixamo', 'ue5', 'vrm', 'unity'].flatMap((preset) => ['bvh', 'glb', 'fbx'].map((format) => `${preset} ${format}`));

describe.each(NAMES)('Blender imports the walk on the %s rig', (name) => {
  const get = (): { c: RigCase; r: Report } => {
    const c = cases.find((k) => k.name === name);
    const r = reports.get(name);
    if (!c || !r) throw new Error(`no report for ${name}`);
    if (r.error) throw new Error(`Blender could not import ${name}: ${r.error}`);
    return { c, r };
  };

  it('with the rig\'s bone names and hierarchy', () => {
    const { c, r } = get();
    expect([...r.bones].sort()).toEqual(Object.keys(c.parents).sort());
    expect(r.parents).toEqual(c.parents);
  });

  it('with every driven bone within 2 cm of our joints (times the leg-length ratio) at every frame', () => {
    const { r } = get();
    const worst = Object.entries(r.joint_max_error_m).map(([bone, m]) => `${bone} ${(m * 100).toFixed(2)} cm`).join(', ');
    console.log(`${name}: ${worst}`);
    expect(r.max_error_m, worst).toBeLessThan(TOLERANCE_M);
  });
});

describe.each(NAMES.filter((n) => n.endsWith('glb')))('The walk on the %s rig', (name) => {
  it('passes gltf-validator with no errors or warnings', async () => {
    const file = cases.find((k) => k.name === name)?.file;
    if (!file) throw new Error(`no case ${name}`);
    const validator = createRequire(import.meta.url)('gltf-validator') as { validateBytes(data: Uint8Array): Promise<{ issues: { numErrors: number; numWarnings: number; messages: unknown[] } }> };
    const report = await validator.validateBytes(new Uint8Array(readFileSync(file)));
    expect(report.issues.messages).toEqual([]);
    expect([report.issues.numErrors, report.issues.numWarnings]).toEqual([0, 0]);
  });
});
