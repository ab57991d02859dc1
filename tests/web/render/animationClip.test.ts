import { describe, expect, it } from 'vitest';
import { buildAnimationClip } from '../../../web/src/render/animationClip';
import { bindOffsets } from '../../../web/src/render/bindPose';
import { solveMotion } from '../../../web/src/render/boneSolver';
import { boneNames, buildHumanoid } from '../../../web/src/render/humanoid';
import { checkMotionSpec } from '../../../web/src/render/motionSpec';
import { boneScales, FPS, jitter, jointsFromTrack, maxJointError, tPoseSpec, walkTrack } from './helpers/syntheticMotion';
import { sampleClipPositions } from './helpers/sampleClip';

describe('buildAnimationClip', () => {
  const skeleton = checkMotionSpec(tPoseSpec());

  it('has a quaternion and a position track per bone, one key per frame', () => {
    const joints = jointsFromTrack(walkTrack(30), boneScales(1));
    const clip = buildAnimationClip(solveMotion(skeleton, joints, 30, FPS), boneNames(skeleton));
    expect(clip.tracks).toHaveLength(44);
    expect(clip.tracks.map((t) => t.name)).toContain('l_knee.quaternion');
    expect(clip.tracks.every((t) => t.times.length === 30)).toBe(true);
    expect(clip.duration).toBeCloseTo(29 / FPS, 6);
  });

  it('played by an AnimationMixer on the skinned humanoid, puts bones on the joints within 1 mm', () => {
    const joints = jitter(jointsFromTrack(walkTrack(50), boneScales(2)), 0.01, 3);
    const solved = solveMotion(skeleton, joints, 50, FPS);
    const humanoid = buildHumanoid(skeleton, bindOffsets(skeleton, solved));
    const clip = buildAnimationClip(solved, boneNames(skeleton));
    const sampled = sampleClipPositions(humanoid.group, clip, humanoid.bones, 50, FPS);
    expect(maxJointError(sampled, joints)).toBeLessThan(1e-3);
  });
});
