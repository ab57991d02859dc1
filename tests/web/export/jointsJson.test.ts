import { describe, expect, it } from 'vitest';
import { exportJointsJSON, parseJointsJSON } from '../../../web/src/export/jointsJson';
import { boneScales, FPS, jointsFromTrack, maxJointError, SMPL_PARENTS, tPoseSpec, walkTrack } from '../render/helpers/syntheticMotion';

describe('exportJointsJSON', () => {
  it('round-trips joints within a micrometre, with skeleton, fps and metadata', () => {
    const joints = jointsFromTrack(walkTrack(30), boneScales(1));
    const text = exportJointsJSON(joints, 30, FPS, tPoseSpec(), { prompt: 'a person walks', seed: 7 });
    const back = parseJointsJSON(text);
    expect(back).toMatchObject({ frames: 30, fps: FPS, parents: SMPL_PARENTS, meta: { prompt: 'a person walks', seed: 7 } });
    expect(maxJointError(back.joints, joints)).toBeLessThan(2e-6);
    expect(JSON.parse(text)).toMatchObject({ format: 'mlct-joints', version: 1, units: 'm', up: '+Y', forward: '+Z' });
  });

  it('rejects mismatched lengths and foreign files with a reason', () => {
    expect(() => exportJointsJSON(new Float32Array(10), 1, FPS, tPoseSpec())).toThrow(/expected 1\*22\*3/);
    expect(() => parseJointsJSON('{"format": "other"}')).toThrow(/format is other/);
  });
});
