/**
 * The solved motion as a three.js AnimationClip: per bone a quaternion track and a
 * position track (positions carry the generated bone lengths, see boneSolver.ts).
 * The GLB exporter writes this clip; tests sample it with an AnimationMixer.
 */
import { AnimationClip, QuaternionKeyframeTrack, VectorKeyframeTrack } from 'three';
import type { SolvedMotion } from './boneSolver';

/** Clip named `name` with one key per motion frame at t = f / fps seconds. */
export function buildAnimationClip(solved: SolvedMotion, boneNames: readonly string[], name = 'motion'): AnimationClip {
  const { frames, fps, jointCount } = solved;
  if (boneNames.length !== jointCount) {
    throw new Error(`buildAnimationClip: ${boneNames.length} bone names for ${jointCount} joints`);
  }
  const times = Float32Array.from({ length: frames }, (_, f) => f / fps);
  const tracks = boneNames.flatMap((bone, j) => {
    const quaternions = new Float32Array(frames * 4);
    const positions = new Float32Array(frames * 3);
    for (let f = 0; f < frames; f++) {
      quaternions.set(solved.rotations.subarray((f * jointCount + j) * 4, (f * jointCount + j + 1) * 4), f * 4);
      positions.set(solved.translations.subarray((f * jointCount + j) * 3, (f * jointCount + j + 1) * 3), f * 3);
    }
    return [
      new QuaternionKeyframeTrack(`${bone}.quaternion`, times, quaternions),
      new VectorKeyframeTrack(`${bone}.position`, times, positions),
    ];
  });
  // Duration from the last key, (frames - 1) / fps; a one-frame motion lasts 0 s.
  return new AnimationClip(name, -1, tracks);
}
