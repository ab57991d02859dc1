/** Samples an AnimationClip with three's AnimationMixer and reads joint world positions. */
import { AnimationMixer, LoopOnce, Vector3, type AnimationClip, type Object3D } from 'three';

/** World positions (frames, J, 3) flat of `joints` at t = f / fps for f < frames. */
export function sampleClipPositions(
  root: Object3D, clip: AnimationClip, joints: readonly Object3D[], frames: number, fps: number,
): Float64Array {
  const mixer = new AnimationMixer(root);
  const action = mixer.clipAction(clip);
  // LoopOnce + clamp: the last key (t = duration) is shown instead of wrapping to frame 0.
  action.setLoop(LoopOnce, 1);
  action.clampWhenFinished = true;
  action.play();
  const out = new Float64Array(frames * joints.length * 3);
  const p = new Vector3();
  for (let f = 0; f < frames; f++) {
    action.time = f / fps;
    mixer.update(0);
    root.updateMatrixWorld(true);
    joints.forEach((joint, j) => joint.getWorldPosition(p).toArray(out, (f * joints.length + j) * 3));
  }
  mixer.stopAllAction();
  return out;
}
