import { beforeAll, describe, expect, it } from 'vitest';
import { Matrix4, Quaternion, Vector3, type Bone, type Object3D, type SkinnedMesh } from 'three';
import { GLTFLoader } from 'three/examples/jsm/loaders/GLTFLoader.js';
import { exportGLB } from '../../../web/src/export/glb';
import { buildAnimationClip } from '../../../web/src/render/animationClip';
import { bindOffsets } from '../../../web/src/render/bindPose';
import { solveMotion } from '../../../web/src/render/boneSolver';
import { boneNames, buildHumanoid } from '../../../web/src/render/humanoid';
import { checkMotionSpec } from '../../../web/src/render/motionSpec';
import { applyPose } from '../../../web/src/render/poseSampler';
import { boneScales, FPS, jitter, jointsFromTrack, maxJointError, SMPL_NAMES, SMPL_PARENTS, tPoseSpec, walkTrack } from '../render/helpers/syntheticMotion';
import { sampleClipPositions } from '../render/helpers/sampleClip';
import { installFileReader } from './nodeFileReader';

async function loadedSkin(buffer: ArrayBuffer): Promise<{ mesh: SkinnedMesh; bones: Bone[]; scene: Object3D; animations: import('three').AnimationClip[] }> {
  const gltf = await new GLTFLoader().parseAsync(buffer, '');
  let mesh: SkinnedMesh | undefined;
  gltf.scene.traverse((o: Object3D) => { if ((o as SkinnedMesh).isSkinnedMesh) mesh = o as SkinnedMesh; });
  if (!mesh) throw new Error('GLB has no skinned mesh');
  const bones = SMPL_NAMES.map((name) => mesh!.skeleton.getBoneByName(name)!);
  gltf.scene.updateMatrixWorld(true);
  return { mesh, bones, scene: gltf.scene, animations: gltf.animations };
}

beforeAll(installFileReader);

const FRAMES = 40;

function exportedWalk() {
  const skeleton = checkMotionSpec(tPoseSpec());
  const joints = jitter(jointsFromTrack(walkTrack(FRAMES), boneScales(21)), 0.02, 22);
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

  it('parses back with GLTFLoader and its animation puts the bones on the stretching joints within 1 mm', async () => {
    const { joints, humanoid, clip } = exportedWalk();
    const { scene, bones, animations } = await loadedSkin(
      await exportGLB({ getSkinnedMesh: () => humanoid.mesh, getAnimationClip: () => clip }));
    expect(animations).toHaveLength(1);
    const sampled = sampleClipPositions(scene, animations[0], bones, FRAMES, FPS);
    expect(maxJointError(sampled, joints)).toBeLessThan(1e-3);
  });

  it('rests each bone with its +Y axis along the bone (at its child, the children\'s mean, or along the leaf)', async () => {
    const { humanoid, clip } = exportedWalk();
    const { bones } = await loadedSkin(await exportGLB({ getSkinnedMesh: () => humanoid.mesh, getAnimationClip: () => clip }));
    const at = bones.map((b) => b.getWorldPosition(new Vector3()));
    const axes = bones.map((b) => new Vector3(0, 1, 0).applyQuaternion(b.getWorldQuaternion(new Quaternion())));
    SMPL_PARENTS.forEach((p, j) => {
      const kids = SMPL_PARENTS.flatMap((q, c) => (q === j ? [c] : []));
      const want = kids.length > 0
        ? kids.reduce((sum, c) => sum.add(at[c]), new Vector3()).divideScalar(kids.length).sub(at[j])
        : at[j].clone().sub(at[p]);
      expect(axes[j].dot(want.normalize())).toBeGreaterThan(1 - 1e-6);
    });
    expect(axes.filter((a) => a.y > 0.99).length).toBeLessThan(10); // not every bone straight up
  });

  it('writes inverse bind matrices that invert the rest pose and keep the body where the viewer binds it', async () => {
    const { humanoid, clip } = exportedWalk();
    const { mesh, bones } = await loadedSkin(await exportGLB({ getSkinnedMesh: () => humanoid.mesh, getAnimationClip: () => clip }));
    bones.forEach((bone, j) => {
      const product = new Matrix4().multiplyMatrices(mesh.skeleton.boneInverses[j], bone.matrixWorld);
      product.elements.forEach((v, k) => expect(v).toBeCloseTo(new Matrix4().elements[k], 5));
      // The viewer's bones rest with identity rotations at the same joint positions.
      expect(bone.getWorldPosition(new Vector3()).distanceTo(new Vector3().setFromMatrixPosition(humanoid.mesh.skeleton.boneInverses[j].clone().invert()))).toBeLessThan(1e-6);
    });
    const vertices = mesh.geometry.getAttribute('position');
    expect(vertices.count).toBe(humanoid.mesh.geometry.getAttribute('position').count);
  });

  it('gives the live pose back', async () => {
    const { humanoid, clip } = exportedWalk();
    const before = humanoid.bones.map((b) => b.quaternion.clone());
    await exportGLB({ getSkinnedMesh: () => humanoid.mesh, getAnimationClip: () => clip });
    humanoid.bones.forEach((b, j) => expect(b.quaternion.equals(before[j])).toBe(true));
  });

  it('rejects a viewer without a motion', async () => {
    const { humanoid } = exportedWalk();
    await expect(exportGLB({ getSkinnedMesh: () => humanoid.mesh, getAnimationClip: () => null })).rejects.toThrow(/setMotion/);
  });
});
