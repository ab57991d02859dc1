/**
 * Camera placement from the motion: frame the whole path when a motion arrives, and
 * in follow mode slide camera and orbit target together with the root so the user's
 * chosen viewing angle and distance are kept.
 */
import { Box3, Vector3, type Object3D } from 'three';
import type { JointArray } from './boneSolver';

/** Bounds of every joint over every frame, metres. */
export function motionBounds(joints: JointArray): Box3 {
  const box = new Box3();
  const p = new Vector3();
  for (let i = 0; i + 2 < joints.length; i += 3) box.expandByPoint(p.set(joints[i], joints[i + 1], joints[i + 2]));
  return box;
}

/**
 * A motion whose pelvis travels this far (horizontally, from its first frame) is locomotion: a
 * view of its whole path would show the figure at a third of its size or less (frameBounds
 * frames a sphere of at least 1 m radius), so the camera follows the root instead.
 */
export const LOCOMOTION_PATH_M = 3;

/** The farthest the root (joint 0) gets from where it starts, horizontally, metres. */
export function rootTravel(joints: JointArray, frames: number, jointCount: number): number {
  let farthest = 0;
  for (let f = 1; f < frames; f++) {
    const i = f * jointCount * 3;
    farthest = Math.max(farthest, Math.hypot(joints[i] - joints[0], joints[i + 2] - joints[2]));
  }
  return farthest;
}

/** Follow the root for locomotion (runs, dashes), frame the whole path for anything else. */
export function isLocomotion(joints: JointArray, frames: number, jointCount: number): boolean {
  return rootTravel(joints, frames, jointCount) >= LOCOMOTION_PATH_M;
}

/** Bounds of one frame's joints: the body as the follow camera frames it. */
export function frameOfBounds(joints: JointArray, frame: number, jointCount: number): Box3 {
  const start = frame * jointCount * 3;
  return motionBounds(joints.subarray(start, start + jointCount * 3));
}

/** Orbit target height: a fixed chest height, so follow mode does not bob with the pelvis. */
export const TARGET_HEIGHT_M = 0.9;

/**
 * Moves `camera` and `target` by the same offset so the target sits above the root
 * at TARGET_HEIGHT_M: the view direction and distance do not change.
 */
export function followRoot(camera: Object3D, target: Vector3, rootX: number, rootZ: number): void {
  const dx = rootX - target.x;
  const dy = TARGET_HEIGHT_M - target.y;
  const dz = rootZ - target.z;
  camera.position.x += dx; camera.position.y += dy; camera.position.z += dz;
  target.set(rootX, TARGET_HEIGHT_M, rootZ);
}

/** Distance at which a sphere of `radius_m` fills a vertical field of view of `fovDegrees`. */
export function framingDistance(radius_m: number, fovDegrees: number): number {
  return radius_m / Math.sin((fovDegrees * Math.PI) / 360);
}

/**
 * Looks at the centre of `bounds` from the camera's current direction, far enough
 * that the whole motion path is in view.
 */
export function frameBounds(camera: Object3D & { fov: number }, target: Vector3, bounds: Box3): void {
  const centre = bounds.getCenter(new Vector3());
  centre.y = TARGET_HEIGHT_M;
  const radius = Math.max(bounds.getSize(new Vector3()).length() / 2, 1);
  const direction = new Vector3().subVectors(camera.position, target).normalize();
  camera.position.copy(centre).addScaledVector(direction, framingDistance(radius, camera.fov));
  target.copy(centre);
}
