import { describe, expect, it } from 'vitest';
import { Quaternion } from 'three';
import { forwardKinematics, MotionSolver, solveMotion } from '../../../web/src/render/boneSolver';
import { checkMotionSpec } from '../../../web/src/render/motionSpec';
import {
  armsDownSpec, boneScales, FPS, jitter, jointsFromTrack, maxJointError, randomTrack, tPoseSpec, walkTrack,
} from './helpers/syntheticMotion';

const MM = 1e-3;

describe('solveMotion', () => {
  const skeleton = checkMotionSpec(tPoseSpec());

  it('reproduces a walk with other bone lengths within 1 mm', () => {
    const joints = jointsFromTrack(walkTrack(120), boneScales(1));
    const solved = solveMotion(skeleton, joints, 120, FPS);
    expect(maxJointError(forwardKinematics(skeleton, solved), joints)).toBeLessThan(MM);
  });

  it('reproduces random poses within 1 mm', () => {
    const joints = jointsFromTrack(randomTrack(200, 3), boneScales(2));
    const solved = solveMotion(skeleton, joints, 200, FPS);
    expect(maxJointError(forwardKinematics(skeleton, solved), joints)).toBeLessThan(MM);
  });

  it('reproduces bones that stretch from frame to frame (jittered joints) within 1 mm', () => {
    const joints = jitter(jointsFromTrack(walkTrack(60), boneScales(4)), 0.02, 5);
    const solved = solveMotion(skeleton, joints, 60, FPS);
    expect(maxJointError(forwardKinematics(skeleton, solved), joints)).toBeLessThan(MM);
  });

  it('does not assume a T-pose rest (HumanML3D arms-down directions)', () => {
    const armsDown = checkMotionSpec(armsDownSpec());
    const joints = jointsFromTrack(walkTrack(40), boneScales(6));
    const solved = solveMotion(armsDown, joints, 40, FPS);
    expect(maxJointError(forwardKinematics(armsDown, solved), joints)).toBeLessThan(MM);
  });

  it('gives single-child bones pure swings and childless bones the identity', () => {
    // Shortest arc: the rotation axis is perpendicular to the bone's rest direction (no twist).
    const joints = jointsFromTrack(walkTrack(30), boneScales(1));
    const solved = solveMotion(skeleton, joints, 30, FPS);
    const rest = skeleton.spec.restPose;
    for (let f = 0; f < 30; f++) {
      for (let j = 0; j < 22; j++) {
        const q = new Quaternion().fromArray(solved.rotations, (f * 22 + j) * 4);
        const kids = skeleton.children[j];
        if (kids.length === 0) {
          expect(Math.abs(q.w)).toBeCloseTo(1, 6);
        } else if (kids.length === 1) {
          const d = rest[kids[0]].map((v, k) => v - rest[j][k]);
          const axisDotRest = (q.x * d[0] + q.y * d[1] + q.z * d[2]) / Math.hypot(...d);
          expect(Math.abs(axisDotRest)).toBeLessThan(1e-6);
        }
      }
    }
  });

  it('keeps root translation equal to the pelvis position and quaternions hemisphere-continuous', () => {
    const joints = jointsFromTrack(walkTrack(80), boneScales(1));
    const solved = solveMotion(skeleton, joints, 80, FPS);
    for (let f = 0; f < 80; f++) {
      for (let k = 0; k < 3; k++) expect(solved.translations[f * 66 + k]).toBeCloseTo(joints[f * 66 + k], 6);
      if (f === 0) continue;
      for (let j = 0; j < 22; j++) {
        const a = new Quaternion().fromArray(solved.rotations, ((f - 1) * 22 + j) * 4);
        const b = new Quaternion().fromArray(solved.rotations, (f * 22 + j) * 4);
        expect(a.dot(b)).toBeGreaterThanOrEqual(0);
      }
    }
  });

  it('rejects arrays whose length does not match frames', () => {
    expect(() => solveMotion(skeleton, new Float32Array(65), 1, FPS)).toThrow(/expected 1\*22\*3/);
  });
});

describe('MotionSolver', () => {
  const skeleton = checkMotionSpec(tPoseSpec());
  const joints = jointsFromTrack(randomTrack(200, 7), boneScales(3));
  const whole = solveMotion(skeleton, joints, 200, FPS);

  it('solves only the frames asked for, each as solveMotion does', () => {
    const solver = new MotionSolver(skeleton, joints, 200, FPS);
    const part = solver.solveTo(49);
    expect(Array.from(part.rotations.subarray(0, 50 * 88))).toEqual(Array.from(whole.rotations.subarray(0, 50 * 88)));
    expect(Array.from(part.translations.subarray(0, 50 * 66))).toEqual(Array.from(whole.translations.subarray(0, 50 * 66)));
    expect(part.rotations.subarray(50 * 88).every((v) => v === 0)).toBe(true);
  });

  it('gives the same motion whatever the steps it was solved in (hemispheres included)', () => {
    const solver = new MotionSolver(skeleton, joints, 200, FPS);
    solver.solveTo(0);
    solver.solveTo(17);
    solver.solveTo(3); // already solved: nothing changes
    const done = solver.solveTo(1e9); // clamped to the last frame
    expect(Array.from(done.rotations)).toEqual(Array.from(whole.rotations));
    expect(Array.from(done.translations)).toEqual(Array.from(whole.translations));
    expect(solver.complete()).toBe(done);
  });
});

