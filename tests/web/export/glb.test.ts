import { beforeAll, describe, expect, it } from 'vitest';
import type { Object3D, SkinnedMesh } from 'three';
import { GLTFLoader } from 'three/examples/jsm/loaders/GLTFLoader.js';
import { exportGLB } from '../../../web/src/export/glb';
import { buildAnimationClip } from '../../../web/src/render/animationClip';
import { bindOffsets } from '../../../web/src/render/bindPose';
import { solveMotion } from '../../../web/src/render/boneSolver';
import { boneNames, buildHumanoid } from '../../../web/src/render/humanoid';
import { checkMotionSpec } from '../../../web/src/render/motionSpec';
import { applyPose } from '../../../web/src/render/poseSampler';
import { boneScales, FPS, jitter, jointsFromTrack, maxJointError, SMPL_NAMES, tPoseSpec, walkTrack } from '../render/helpers/syntheticMotion';
import { sampleClipPositions } from '../render/helpers/sampleClip';

/**
 * GLTFExporter reads its merged Blob back with FileReader, which Node lacks (Blob it has).
 * This is the minimal stand-in for readAsArrayBuffer + onloadend; the browser has the real one.
 */
beforeAll(() => {
  if ('FileReader' in globalThis) return;
  class NodeFileReader {
    result: ArrayBuffer | null = null;
    onloadend: (() => void) | null = null;
    readAsArrayBuffer(blob: Blob): void {
      void blob.arrayBuffer().then((buffer) => {
        this.result = buffer;
        this.onloadend?.();
      });
    }
  }
  Object.assign(globalThis, { FileReader: NodeFileReader });
});

const FRAMES = 40;

function exportedWalk() {
  const skeleton = checkMotionSpec(tPoseSpec());
  const joints = jitter(jointsFromTrack(walkTrack(FRAMES), boneScales(21)), 0.005, 22);
  const solved = solveMotion(skeleton, joints, FRAMES, FPS);
  const humanoid = buildHumanoid(skeleton, bindOffsets(skeleton, solved));
  const clip = buildAnimationClip(solved, boneNames(skeleton));
  // Leave the live pose mid-motion: the export must still write the bind pose.
  applyPose(solved, 1.0, humanoid.bones);
  return { joints, humanoid, clip };
}

interface GlbJson {
  asset: { version: string };
  skins: { joints: number[] }[];
  animations: { channels: { target: { node: number; path: string } }[] }[];
  nodes: { name?: string }[];
}

/** Splits a GLB into its JSON chunk (glTF 2.0 spec, section 4.4: 12-byte header, then chunks). */
function glbJson(buffer: ArrayBuffer): GlbJson {
  const view = new DataView(buffer);
  expect(view.getUint32(0, true)).toBe(0x46546c67); // 'glTF'
  expect(view.getUint32(4, true)).toBe(2);
  expect(view.getUint32(8, true)).toBe(buffer.byteLength);
  expect(view.getUint32(16, true)).toBe(0x4e4f534a); // 'JSON'
  const length = view.getUint32(12, true);
  return JSON.parse(new TextDecoder().decode(new Uint8Array(buffer, 20, length))) as GlbJson;
}

describe('exportGLB', () => {
  it('writes a GLB with one skin of 22 joints and a rotation + translation channel per bone', async () => {
    const { humanoid, clip } = exportedWalk();
    const json = glbJson(await exportGLB({ getSkinnedMesh: () => humanoid.mesh, getAnimationClip: () => clip }));
    expect(json.asset.version).toBe('2.0');
    expect(json.skins).toHaveLength(1);
    expect(json.skins[0].joints.map((n) => json.nodes[n].name)).toEqual(SMPL_NAMES);
    const channels = json.animations[0].channels;
    expect(channels.filter((c) => c.target.path === 'rotation')).toHaveLength(22);
    expect(channels.filter((c) => c.target.path === 'translation')).toHaveLength(22);
  });

  it('parses back with GLTFLoader and its animation puts the bones on the joints within 1 mm', async () => {
    const { joints, humanoid, clip } = exportedWalk();
    const buffer = await exportGLB({ getSkinnedMesh: () => humanoid.mesh, getAnimationClip: () => clip });
    const gltf = await new GLTFLoader().parseAsync(buffer, '');
    let mesh: SkinnedMesh | undefined;
    gltf.scene.traverse((o: Object3D) => { if ((o as SkinnedMesh).isSkinnedMesh) mesh = o as SkinnedMesh; });
    expect(mesh).toBeDefined();
    const bones = SMPL_NAMES.map((name) => mesh!.skeleton.getBoneByName(name)!);
    expect(gltf.animations).toHaveLength(1);
    const sampled = sampleClipPositions(gltf.scene, gltf.animations[0], bones, FRAMES, FPS);
    expect(maxJointError(sampled, joints)).toBeLessThan(1e-3);
  });

  it('exports the bind pose as the rest transforms and gives the live pose back', async () => {
    const { humanoid, clip } = exportedWalk();
    const before = humanoid.bones.map((b) => b.quaternion.clone());
    const gltf = await new GLTFLoader().parseAsync(
      await exportGLB({ getSkinnedMesh: () => humanoid.mesh, getAnimationClip: () => clip }), '');
    gltf.scene.traverse((o: Object3D) => {
      if ((o as { isBone?: boolean }).isBone) expect(Math.abs(o.quaternion.w)).toBeCloseTo(1, 6);
    });
    humanoid.bones.forEach((b, j) => expect(b.quaternion.equals(before[j])).toBe(true));
  });

  it('rejects a viewer without a motion', async () => {
    const { humanoid } = exportedWalk();
    await expect(exportGLB({ getSkinnedMesh: () => humanoid.mesh, getAnimationClip: () => null })).rejects.toThrow(/setMotion/);
  });
});
