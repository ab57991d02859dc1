/**
 * Bones of fixed length for a rotation-only BVH: a cleaned motion (web/src/motion/cleanup.ts)
 * keeps every bone at one length, so fixed OFFSETs and rotations reproduce it, and the file
 * reads the same in every importer (three.js's BVHLoader adds position channels to the OFFSETs
 * where Blender replaces them).
 *
 * One rotation cannot aim several children when the angles between them change (pelvis ->
 * hips and spine, spine3 -> neck and collars). So a joint with several children keeps as its
 * direct child the one that continues its own bone (for the root, the one pointing up), aims it
 * exactly and twists about it to best fit the others; every other child hangs from a branch
 * joint at the parent (OFFSET zero) that aims that child alone. Float64 throughout and rule for
 * rule python/mlct/motion_io/rigid_fit.py, so both write the same file byte for byte
 * (tests/vectors/motion_export.json).
 */
import { Matrix4, Quaternion, Vector3 } from 'three';
import { median } from '../render/bindPose';
import type { JointArray } from '../render/boneSolver';
import { restOffsets, type SkeletonTopology } from '../render/motionSpec';

/** Below this length (metres) a bone has no direction (as the bone solver's). */
const MIN_BONE_LENGTH_M = 1e-6;
/** A bone changing length by more than this (metres) cannot be written with fixed OFFSETs. */
export const MAX_LENGTH_CHANGE_M = 5e-5;

export interface RigidBones {
  /** (J, 3) fixed offset of each joint from its parent: rest direction times median length; root zeros. */
  readonly offsets: Float64Array;
  /** Per joint: whether a branch joint sits between it and its parent. */
  readonly branched: readonly boolean[];
  /** (frames, J, 4) local quaternions x, y, z, w, relative to the joint's BVH parent (its branch if it has one). */
  readonly rotations: Float64Array;
  /** (frames, J, 4) local quaternion of the branch joint above each branched joint (zeros elsewhere). */
  readonly branchRotations: Float64Array;
}

/**
 * |sin x| at or above this is gimbal lock for Z-X-Y Euler angles: Y is set to zero and Z takes
 * the whole turn. three.js's Euler uses 0.9999999, which can be off by a millimetre just short
 * of the lock; this is off by micrometres at most. bvh_writer.py's GIMBAL_LOCK.
 */
const GIMBAL_LOCK = 1 - 1e-12;
const DEGREES = 180 / Math.PI;

/** Z-X-Y Euler angles in degrees (z, x, y: the channel order) of R = Rz Rx Ry; bvh_writer.py's euler_degrees. */
export function eulerZXY(q: Quaternion, matrix = new Matrix4()): [number, number, number] {
  const m = matrix.makeRotationFromQuaternion(q).elements; // column-major: m[col * 4 + row]
  const m32 = m[6];
  const x = Math.asin(Math.min(Math.max(m32, -1), 1));
  if (Math.abs(m32) < GIMBAL_LOCK) return [Math.atan2(-m[4], m[5]) * DEGREES, x * DEGREES, Math.atan2(-m[2], m[10]) * DEGREES];
  return [Math.atan2(m[1], m[0]) * DEGREES, x * DEGREES, 0];
}

/** The branch joint between a joint with several children and one of them. */
export function branchName(parent: string, child: string): string {
  return `${parent}_to_${child}`;
}

/** Solves fixed offsets and rotations that reproduce `joints`; throws when a bone changes length. */
export function solveRigid(skeleton: SkeletonTopology, joints: JointArray, frames: number, names: readonly string[]): RigidBones {
  const n = skeleton.jointCount;
  const { parents } = skeleton.spec;
  const rest = restOffsets(skeleton);
  const dir = Array.from({ length: n }, (_, j) => {
    const v = new Vector3().fromArray(rest, j * 3);
    return j === skeleton.root ? v : v.divideScalar(Math.sqrt(v.x * v.x + v.y * v.y + v.z * v.z));
  });
  const offsets = new Float64Array(n * 3);
  const column = new Float64Array(frames);
  const bone = (f: number, j: number, c: number, out: Vector3) =>
    out.set(joints[(f * n + c) * 3] - joints[(f * n + j) * 3], joints[(f * n + c) * 3 + 1] - joints[(f * n + j) * 3 + 1],
      joints[(f * n + c) * 3 + 2] - joints[(f * n + j) * 3 + 2]);
  const v = new Vector3();
  for (let j = 0; j < n; j++) {
    const p = parents[j];
    if (p === -1) continue;
    for (let f = 0; f < frames; f++) column[f] = norm(bone(f, p, j, v));
    const length = median(column);
    let change = 0;
    for (let f = 0; f < frames; f++) change = Math.max(change, Math.abs(column[f] - length));
    if (change > MAX_LENGTH_CHANGE_M) {
      throw new Error(`bone ${names[p]}->${names[j]} changes length by ${(change * 1e3).toFixed(2)} mm: a rotation-only BVH needs fixed bone lengths (a cleaned motion); write this one with per-joint positions`);
    }
    dir[j].clone().multiplyScalar(length).toArray(offsets, j * 3);
  }
  const main = mainChildren(skeleton, dir);
  const branched = parents.map((p) => p !== -1 && main[p] !== -1);
  parents.forEach((p, j) => { if (branched[j] && main[p] === j) branched[j] = false; });

  const rotations = new Float64Array(frames * n * 4);
  const branchRotations = new Float64Array(frames * n * 4);
  const world = Array.from({ length: n }, () => new Quaternion());
  const branch = Array.from({ length: n }, () => new Quaternion());
  const local = new Quaternion();
  const frame = new Quaternion();
  const inverse = new Quaternion();
  const target = new Vector3();
  for (let f = 0; f < frames; f++) {
    for (const j of skeleton.order) {
      const p = parents[j];
      frame.identity();
      if (p !== -1) frame.copy(world[p]);
      if (branched[j]) frame.multiply(branch[j]);
      inverse.copy(frame).invert();
      const kids = skeleton.children[j];
      if (kids.length === 1) aim(dir[kids[0]], bone(f, j, kids[0], target).applyQuaternion(inverse), local);
      else if (kids.length > 1) {
        const others = kids.filter((c) => c !== main[j]);
        aimAndTwist(dir[main[j]], bone(f, j, main[j], new Vector3()).applyQuaternion(inverse),
          others.map((c) => dir[c]), others.map((c) => bone(f, j, c, new Vector3()).applyQuaternion(inverse)), local);
      } else local.identity();
      world[j].multiplyQuaternions(frame, local);
      local.toArray(rotations, (f * n + j) * 4);
      inverse.copy(world[j]).invert();
      for (const c of kids) {
        if (!branched[c]) continue;
        aim(dir[c], bone(f, j, c, target).applyQuaternion(inverse), branch[c]);
        branch[c].toArray(branchRotations, (f * n + c) * 4);
      }
    }
  }
  return { offsets, branched, rotations, branchRotations };
}

/** Per joint with several children, the child whose rest direction is closest to the joint's own (the root's: up); -1 elsewhere. */
function mainChildren(skeleton: SkeletonTopology, dir: readonly Vector3[]): number[] {
  const up = new Vector3(0, 1, 0);
  return skeleton.children.map((kids, j) => {
    if (kids.length < 2) return -1;
    const incoming = j === skeleton.root ? up : dir[j];
    let best = kids[0];
    for (const c of kids) if (dir[c].dot(incoming) > dir[best].dot(incoming)) best = c;
    return best;
  });
}

function norm(v: Vector3): number {
  return Math.sqrt(v.x * v.x + v.y * v.y + v.z * v.z);
}

/** The shortest arc from unit `rest` to the direction of `target`; identity for a target too short to aim at. */
function aim(rest: Vector3, target: Vector3, out: Quaternion): Quaternion {
  const length = norm(target);
  if (length < MIN_BONE_LENGTH_M) return out.identity();
  return out.setFromUnitVectors(rest, target.divideScalar(length));
}

/**
 * Takes `restMain` onto the direction of `targetMain` exactly, turned about that direction by
 * the angle that best fits `restOthers` to the directions of `targetOthers` (least squares over
 * unit vectors; targets too short are left out).
 */
function aimAndTwist(restMain: Vector3, targetMain: Vector3, restOthers: Vector3[], targetOthers: Vector3[], out: Quaternion): Quaternion {
  const length = norm(targetMain);
  const axis = targetMain.clone().divideScalar(Math.max(length, MIN_BONE_LENGTH_M));
  const base = aim(restMain, targetMain.clone(), new Quaternion());
  let sine = 0;
  let cosine = 0;
  restOthers.forEach((rest, k) => {
    const turned = rest.clone().applyQuaternion(base);
    const size = norm(targetOthers[k]);
    if (size < MIN_BONE_LENGTH_M) return;
    const unit = targetOthers[k].clone().divideScalar(size);
    sine += new Vector3().crossVectors(turned, unit).dot(axis);
    cosine += turned.dot(unit) - turned.dot(axis) * unit.dot(axis);
  });
  const angle = length >= MIN_BONE_LENGTH_M ? Math.atan2(sine, cosine) : 0;
  return out.setFromAxisAngle(axis, angle).multiply(base);
}
