/**
 * Exported motions as Blender sees them. For walks of 1 s, 4 s and 9.8 s from the shipped
 * models, `mlct generate` writes .bvh, .glb and .npy; the same joints go through the browser's
 * exporters (web/src/export). Cleaned (the default), the BVH is rotation-only below the root,
 * with branch joints under pelvis and spine3; a raw 4 s walk (`--no-cleanup`) keeps per-joint
 * positions. One Blender process (check_import.py, run by MLCT_BLENDER_PYTHON) imports all
 * sixteen files with the settings docs/EXPORTS.md gives and reports bones, hierarchy, frame rate,
 * keyed frames, joint positions per frame against the .npy and rest bone directions.
 */
import { spawnSync } from 'node:child_process';
import { existsSync, mkdtempSync, readFileSync, rmSync, writeFileSync } from 'node:fs';
import { tmpdir } from 'node:os';
import { dirname, join, resolve } from 'node:path';
import { fileURLToPath } from 'node:url';
import { afterAll, beforeAll, describe, expect, it } from 'vitest';
import { exportBVH } from '../../web/src/export/bvh';
import { exportGLB } from '../../web/src/export/glb';
import { buildAnimationClip } from '../../web/src/render/animationClip';
import { bindOffsets } from '../../web/src/render/bindPose';
import { solveMotion } from '../../web/src/render/boneSolver';
import { boneNames, buildHumanoid } from '../../web/src/render/humanoid';
import { checkMotionSpec, type MotionSpec } from '../../web/src/render/motionSpec';
import { installFileReader } from '../web/export/nodeFileReader';
import { readNpyFloat32 } from '../web/render/helpers/npy';

const REPO = resolve(dirname(fileURLToPath(import.meta.url)), '../..');
const CREATE_VENV = 'python3.11 -m venv .venv-blender && .venv-blender/bin/pip install bpy==5.0.1';
const CLI = join(REPO, '.venv/bin/mlct');
const PROMPT = 'a person walks forward';
const SECONDS = [1, 4, 9.8];
const MM = 1e-3;
/** Each bone's rest head->tail against the direction to its child (or children's mean, or along a leaf). */
const MIN_REST_COSINE = 0.99;

const manifest = JSON.parse(readFileSync(join(REPO, 'public/models/manifest.json'), 'utf8')) as {
  motion: { joint_names: string[]; parents: number[]; rest_pose: number[][]; fps: number };
};
const { joint_names: NAMES, parents: PARENTS, fps: FPS } = manifest.motion;
const SPEC: MotionSpec = { jointNames: NAMES, parents: PARENTS, restPose: manifest.motion.rest_pose, fps: FPS };
/** The rotation-only BVH's branch joint above each of these joints (web/src/export/rigidBones.ts). */
const BRANCH_ABOVE: Record<string, string> = {
  l_hip: 'pelvis_to_l_hip', r_hip: 'pelvis_to_r_hip', l_collar: 'spine3_to_l_collar', r_collar: 'spine3_to_r_collar',
};

/** Bone -> parent bone as Blender should build it: the skeleton, with branch joints in a rotation-only BVH. */
function expectedParents(branches: boolean): Record<string, string | null> {
  const out: Record<string, string | null> = {};
  NAMES.forEach((name, j) => {
    const parent = PARENTS[j] === -1 ? null : NAMES[PARENTS[j]];
    const branch = BRANCH_ABOVE[name];
    if (branches && branch) {
      out[name] = branch;
      out[branch] = parent;
    } else out[name] = parent;
  });
  return out;
}

interface CaseReport {
  name: string;
  error?: string;
  bones: string[];
  parents: Record<string, string | null>;
  scene_fps: number;
  first_frame: number;
  keyed_frames: number[];
  reference_frames: number;
  scale: number[];
  rest_cosine: Record<string, number>;
  max_error_m: number;
}

/** The Blender Python from MLCT_BLENDER_PYTHON, checked to import bpy; throws saying how to make one. */
function blenderPython(): string {
  const python = process.env.MLCT_BLENDER_PYTHON;
  if (!python) {
    throw new Error(`MLCT_BLENDER_PYTHON is not set: create the Blender venv with \`${CREATE_VENV}\` and run with MLCT_BLENDER_PYTHON=.venv-blender/bin/python`);
  }
  const probe = spawnSync(python, ['-c', 'import bpy; print(bpy.app.version_string)'], { cwd: REPO, encoding: 'utf8' });
  if (probe.status !== 0) {
    const why = probe.error?.message ?? probe.stderr.trim().split('\n').pop();
    throw new Error(`MLCT_BLENDER_PYTHON=${python} cannot import bpy (${why}): create it with \`${CREATE_VENV}\``);
  }
  return python;
}

function run(command: string, args: string[], timeout: number): void {
  const result = spawnSync(command, args, { cwd: REPO, encoding: 'utf8', timeout });
  if (result.status !== 0) {
    throw new Error(`${command} ${args.join(' ')} failed (${result.error?.message ?? `exit ${result.status}`}):\n${(result.stderr ?? '').slice(-2000)}`);
  }
}

/** The browser's BVH and GLB of joints the CLI wrote (`cleaned`: the rotation-only BVH, as the page downloads it). */
async function webFiles(npy: string, base: string, cleaned: boolean): Promise<void> {
  const { shape, data } = readNpyFloat32(npy);
  expect(shape.slice(1)).toEqual([NAMES.length, 3]);
  writeFileSync(`${base}.bvh`, exportBVH(data, shape[0], FPS, SPEC, { rotationOnly: cleaned }));
  const skeleton = checkMotionSpec(SPEC);
  const solved = solveMotion(skeleton, data, shape[0], FPS);
  const humanoid = buildHumanoid(skeleton, bindOffsets(skeleton, solved));
  const clip = buildAnimationClip(solved, boneNames(skeleton));
  const glb = await exportGLB({ getSkinnedMesh: () => humanoid.mesh, getAnimationClip: () => clip });
  writeFileSync(`${base}.glb`, Buffer.from(glb));
}

const scratch = mkdtempSync(join(tmpdir(), 'mlct-blender-'));
const RAW_SECONDS = 4;
const RUNS = [...SECONDS.map((s) => ({ seconds: s, stem: `${s}`, cleaned: true })), { seconds: RAW_SECONDS, stem: `raw-${RAW_SECONDS}`, cleaned: false }];
const CASES = RUNS.flatMap(({ seconds: s, stem, cleaned }) => ['cli', 'web'].flatMap((source) => ['bvh', 'glb'].map((format) => ({
  name: `${source} ${format} ${cleaned ? '' : 'raw '}${s} s`, source, format, seconds: s, frames: Math.round(s * FPS), cleaned,
  file: join(scratch, `${source}-${stem}.${format}`), reference: join(scratch, `cli-${stem}.npy`),
}))));
const reports = new Map<string, CaseReport>();

beforeAll(async () => {
  const python = blenderPython();
  if (!existsSync(CLI)) throw new Error(`${CLI} is missing: install the package with \`.venv/bin/pip install -e .[dev]\``);
  installFileReader();
  for (const { seconds: s, stem, cleaned } of RUNS) {
    const out = ['bvh', 'glb', 'npy'].flatMap((ext) => ['--out', join(scratch, `cli-${stem}.${ext}`)]);
    run(CLI, ['generate', PROMPT, '--seconds', String(s), '--seed', '0', ...out, ...(cleaned ? [] : ['--no-cleanup'])], 60_000);
    await webFiles(join(scratch, `cli-${stem}.npy`), join(scratch, `web-${stem}`), cleaned);
  }
  const files = join(scratch, 'files.json');
  const report = join(scratch, 'report.json');
  writeFileSync(files, JSON.stringify({ cases: CASES.map((c) => ({ ...c, fps: FPS, joint_names: NAMES })) }));
  run(python, [join(REPO, 'tests/blender/check_import.py'), '--manifest', files, '--out', report], 120_000);
  const parsed = JSON.parse(readFileSync(report, 'utf8')) as { cases: CaseReport[] };
  parsed.cases.forEach((c) => reports.set(c.name, c));
});

afterAll(() => rmSync(scratch, { recursive: true, force: true }));

describe.each(CASES)('Blender imports the $name file', (c) => {
  const report = (): CaseReport => {
    const r = reports.get(c.name);
    if (!r) throw new Error(`check_import.py reported nothing for ${c.name}`);
    if (r.error) throw new Error(`Blender could not import ${c.name}: ${r.error}`);
    return r;
  };

  // A cleaned motion's BVH adds a branch joint above each of l_hip, r_hip, l_collar, r_collar.
  const branches = c.format === 'bvh' && c.cleaned;
  it(`with ${branches ? '22 + 4 branch' : '22'} bones named and parented as the skeleton, at scale 1`, () => {
    const r = report();
    const parents = expectedParents(branches);
    expect([...r.bones].sort()).toEqual(Object.keys(parents).sort());
    expect(r.parents).toEqual(parents);
    expect(r.scale).toEqual([1, 1, 1]);
  });

  it('at the motion\'s frame rate, one key per motion frame', () => {
    const r = report();
    expect(r.scene_fps).toBe(FPS);
    expect(r.reference_frames).toBe(c.frames);
    expect(r.keyed_frames).toEqual([r.first_frame, r.first_frame + c.frames - 1, c.frames]);
  });

  it('with every joint within 1 mm of the generated joints at every frame', () => {
    expect(report().max_error_m).toBeLessThanOrEqual(MM);
  });

  it('with every rest bone pointing at its child', () => {
    const cosines = report().rest_cosine;
    expect(Object.keys(cosines).sort()).toEqual(Object.keys(expectedParents(branches)).sort());
    for (const [bone, cosine] of Object.entries(cosines)) expect(cosine, bone).toBeGreaterThan(MIN_REST_COSINE);
  });
});
