/**
 * Poses bones at any time between motion frames: playback runs at display rate
 * (60 fps) while motions have 20 fps keys, so rotations are slerped and
 * translations lerped between the two frames around the time.
 */
import { Quaternion, Vector3, type Object3D } from 'three';
import type { SolvedMotion } from './boneSolver';

/** The two keys around a time and the blend between them. */
export interface FrameBlend {
  readonly from: number;
  readonly to: number;
  /** 0 at `from`, 1 at `to`. */
  readonly alpha: number;
}

/** Keys around `time_s`, clamped to the motion (frame f sits at f / fps). */
export function frameBlend(time_s: number, fps: number, frames: number): FrameBlend {
  const position = Math.min(Math.max(time_s * fps, 0), frames - 1);
  const from = Math.floor(position);
  const to = Math.min(from + 1, frames - 1);
  return { from, to, alpha: to === from ? 0 : position - from };
}

const qa = new Quaternion();
const qb = new Quaternion();
const va = new Vector3();
const vb = new Vector3();

/** Sets each bone's local quaternion and position to the motion at `time_s`; bones[j] is joint j. */
export function applyPose(solved: SolvedMotion, time_s: number, bones: readonly Object3D[]): void {
  const { from, to, alpha } = frameBlend(time_s, solved.fps, solved.frames);
  const n = solved.jointCount;
  for (let j = 0; j < n; j++) {
    qa.fromArray(solved.rotations, (from * n + j) * 4);
    qb.fromArray(solved.rotations, (to * n + j) * 4);
    bones[j].quaternion.slerpQuaternions(qa, qb, alpha);
    va.fromArray(solved.translations, (from * n + j) * 3);
    vb.fromArray(solved.translations, (to * n + j) * 3);
    bones[j].position.lerpVectors(va, vb, alpha);
  }
}
