import { describe, expect, it } from 'vitest';
import { Vector3 } from 'three';
import { bindPositions, standOnFloor } from '../../../web/src/render/bindPose';
import { solveMotion } from '../../../web/src/render/boneSolver';
import { buildHumanoid } from '../../../web/src/render/humanoid';
import { checkMotionSpec, restOffsets } from '../../../web/src/render/motionSpec';
import { applyPose } from '../../../web/src/render/poseSampler';
import { boneScales, FPS, jointsFromTrack, maxJointError, SMPL_NAMES, tPoseSpec, walkTrack } from './helpers/syntheticMotion';

describe('buildHumanoid', () => {
  const skeleton = checkMotionSpec(tPoseSpec());
  const offsets = standOnFloor(skeleton, restOffsets(skeleton));
  const humanoid = buildHumanoid(skeleton, offsets);

  it('binds a 22-bone skeleton named after the joints, with the parents of the spec', () => {
    const bones = humanoid.mesh.skeleton.bones;
    expect(bones.map((b) => b.name)).toEqual(SMPL_NAMES);
    bones.forEach((bone, j) => {
      const p = skeleton.spec.parents[j];
      expect(bone.parent).toBe(p === -1 ? humanoid.group : bones[p]);
    });
  });

  it('stands the bind pose on the floor with the rest pose shape', () => {
    const world = new Vector3();
    const positions = bindPositions(skeleton, offsets);
    const lowest = Math.min(...humanoid.bones.map((b) => b.getWorldPosition(world).y));
    expect(lowest).toBeCloseTo(0, 9);
    humanoid.bones.forEach((bone, j) => {
      bone.getWorldPosition(world);
      expect(world.distanceTo(new Vector3().fromArray(positions, j * 3))).toBeLessThan(1e-9);
      // Same shape as the rest pose, shifted: offsets from the pelvis are unchanged.
      const rest = skeleton.spec.restPose;
      expect(positions[j * 3] - positions[0]).toBeCloseTo(rest[j][0] - rest[0][0], 9);
    });
  });

  it('skins every vertex fully to one bone, and every bone with children owns vertices', () => {
    const index = humanoid.mesh.geometry.getAttribute('skinIndex');
    const weight = humanoid.mesh.geometry.getAttribute('skinWeight');
    const owners = new Set<number>();
    for (let v = 0; v < index.count; v++) {
      expect(weight.getX(v)).toBe(1);
      expect(weight.getY(v) + weight.getZ(v) + weight.getW(v)).toBe(0);
      owners.add(index.getX(v));
    }
    for (let j = 0; j < 22; j++) expect(owners.has(j)).toBe(true);
  });

  it('moves skinned vertices with their bone', () => {
    // A vertex owned by the left wrist follows it when the motion moves the wrist.
    const joints = jointsFromTrack(walkTrack(10), boneScales(1));
    const solved = solveMotion(skeleton, joints, 10, FPS);
    applyPose(solved, 9 / FPS, humanoid.bones);
    humanoid.group.updateMatrixWorld(true);
    expect(maxJointError(humanoid.bones.flatMap((b) => b.getWorldPosition(new Vector3()).toArray()),
      joints.subarray(9 * 66, 10 * 66))).toBeLessThan(1e-3);
    const index = humanoid.mesh.geometry.getAttribute('skinIndex');
    const position = humanoid.mesh.geometry.getAttribute('position');
    let v = 0;
    while (index.getX(v) !== 20) v++;
    const bindVertex = new Vector3().fromBufferAttribute(position, v);
    const wristBind = new Vector3().fromArray(bindPositions(skeleton, offsets), 20 * 3);
    const posed = humanoid.mesh.applyBoneTransform(v, new Vector3().fromBufferAttribute(position, v));
    const wristNow = humanoid.bones[20].getWorldPosition(new Vector3());
    // Rigid skinning keeps the vertex's distance to its bone.
    expect(posed.distanceTo(wristNow)).toBeCloseTo(bindVertex.distanceTo(wristBind), 5);
  });
});
