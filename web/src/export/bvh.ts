/**
 * BVH writer, in two forms. Rotation-only (`rotationOnly`, for cleaned motions, whose bones
 * keep one length): position channels on the root only, fixed OFFSETs and Z-X-Y rotations
 * below it, with a branch joint per extra child of a joint with several (rigidBones.ts says
 * why); every reader, three.js's BVHLoader with its defaults included, reproduces the joints.
 * Per-joint positions (raw motions): the hierarchy from the motion's bind skeleton (rest
 * directions, the motion's median bone lengths), then per frame every joint's position
 * channels and Z-X-Y Euler rotations from the bone solver. Rotation channels apply in the listed
 * order (R = Rz Rx Ry, intrinsic), the convention of three.js's BVHLoader, Blender and
 * python/mlct/bvh.py.
 *
 * Generated bones stretch by centimetres from frame to frame, which fixed offsets cannot
 * follow, so every joint's position channels carry its solved translation: they replace
 * the joint's OFFSET (Biovision's convention, Blender's and python/mlct/bvh.py's), and
 * the file reproduces the joints exactly. three.js's BVHLoader adds them to the OFFSET
 * instead; docs/EXPORTS.md shows the correction. `mlct generate --out x.bvh` writes the
 * same numbers (tests/vectors/motion_export.json).
 */
import { Euler, Matrix4, Quaternion } from 'three';
import { bindOffsets } from '../render/bindPose';
import { solveMotion, type JointArray } from '../render/boneSolver';
import { checkMotionSpec, type MotionSpec, type SkeletonTopology } from '../render/motionSpec';
import { branchName, eulerZXY, solveRigid } from './rigidBones';

export interface BvhOptions {
  /** Multiplies every length; 1 writes metres (Blender's default import scale), 100 centimetres. */
  readonly unitScale?: number;
  /** Decimal places of every number; 6 keeps micrometres and micro-degrees. */
  readonly decimals?: number;
  /** Fixed bones, rotations only below the root (a cleaned motion; throws if a bone changes length). */
  readonly rotationOnly?: boolean;
}

/** End Site length as a fraction of the leaf's own bone, so tools draw a visible last bone... */
const END_SITE_FRACTION = 0.5;
/** ...and never shorter (metres): Blender drops bones under a millimetre. */
const MIN_END_SITE_M = 0.01;
const ROTATION_ORDER = 'ZXY';
const ROTATIONS = 'Zrotation Xrotation Yrotation';
const CHANNELS = `CHANNELS 6 Xposition Yposition Zposition ${ROTATIONS}`;

/** BVH text of `joints` ((frames, J, 3) flat, metres) at `fps`. */
export function exportBVH(joints: JointArray, frames: number, fps: number, motionSpec: MotionSpec, options: BvhOptions = {}): string {
  const scale = options.unitScale ?? 1;
  const decimals = options.decimals ?? 6;
  if (!(scale > 0)) throw new Error(`exportBVH: unitScale must be positive, got ${scale}`);
  const skeleton = checkMotionSpec(motionSpec);
  const format = numberFormat(scale, decimals);
  if (options.rotationOnly) return rotationOnlyBVH(skeleton, joints, frames, fps, format);
  const { num, vec } = format;
  const solved = solveMotion(skeleton, joints, frames, fps);
  const offsets = bindOffsets(skeleton, solved);

  const lines = ['HIERARCHY'];
  const names = bvhNames(skeleton);
  const writeJoint = (j: number, depth: number) => {
    const pad = '\t'.repeat(depth);
    const isRoot = j === skeleton.root;
    lines.push(`${pad}${isRoot ? 'ROOT' : 'JOINT'} ${names[j]}`, `${pad}{`);
    // The root's OFFSET is zero: its position channels carry the world position, whichever
    // way a reader combines the two (BVHLoader adds them, Biovision replaces).
    lines.push(`${pad}\tOFFSET ${isRoot ? vec([0, 0, 0], 0) : vec(offsets, j * 3)}`);
    lines.push(`${pad}\t${CHANNELS}`);
    const kids = skeleton.children[j];
    for (const c of kids) writeJoint(c, depth + 1);
    if (kids.length === 0) {
      lines.push(`${pad}\tEnd Site`, `${pad}\t{`, `${pad}\t\tOFFSET ${vec(endSite(offsets, j), 0)}`, `${pad}\t}`);
    }
    lines.push(`${pad}}`);
  };
  writeJoint(skeleton.root, 0);

  lines.push('MOTION', `Frames: ${frames}`, `Frame Time: ${(1 / fps).toFixed(8)}`);
  const n = skeleton.jointCount;
  const q = new Quaternion();
  const euler = new Euler();
  const degrees = 180 / Math.PI;
  for (let f = 0; f < frames; f++) {
    const values: string[] = [];
    for (const j of skeleton.depthFirst) {
      values.push(vec(solved.translations, (f * n + j) * 3));
      euler.setFromQuaternion(q.fromArray(solved.rotations, (f * n + j) * 4), ROTATION_ORDER);
      values.push(`${num(euler.z * degrees)} ${num(euler.x * degrees)} ${num(euler.y * degrees)}`);
    }
    lines.push(values.join(' '));
  }
  return lines.join('\n') + '\n';
}

interface NumberFormat {
  /** One number at the file's decimals (no "-0.000000"). */
  num(v: number): string;
  /** Three lengths from `o` at `i`, scaled to the file's unit. */
  vec(o: ArrayLike<number>, i: number): string;
}

function numberFormat(scale: number, decimals: number): NumberFormat {
  // toFixed keeps the sign of tiny negatives ("-0.000000"); write those as plain zeros.
  const num = (v: number) => {
    const text = v.toFixed(decimals);
    return /^-0(\.0*)?$/.test(text) ? text.slice(1) : text;
  };
  return { num, vec: (o, i) => `${num(o[i] * scale)} ${num(o[i + 1] * scale)} ${num(o[i + 2] * scale)}` };
}

/** The rotation-only form: root position and rotation, then one rotation per joint and branch joint. */
function rotationOnlyBVH(skeleton: SkeletonTopology, joints: JointArray, frames: number, fps: number, { num, vec }: NumberFormat): string {
  const names = bvhNames(skeleton);
  const bones = solveRigid(skeleton, joints, frames, names);
  const n = skeleton.jointCount;
  const lines = ['HIERARCHY'];
  /** Rotation columns in file order: [joint, from the branch joint above it]. */
  const columns: [number, boolean][] = [];
  const writeJoint = (j: number, depth: number) => {
    const pad = '\t'.repeat(depth);
    const isRoot = j === skeleton.root;
    lines.push(`${pad}${isRoot ? 'ROOT' : 'JOINT'} ${names[j]}`, `${pad}{`, `${pad}\tOFFSET ${vec(bones.offsets, j * 3)}`);
    lines.push(`${pad}\t${isRoot ? CHANNELS : `CHANNELS 3 ${ROTATIONS}`}`);
    columns.push([j, false]);
    const kids = skeleton.children[j];
    for (const c of kids) {
      if (!bones.branched[c]) {
        writeJoint(c, depth + 1);
        continue;
      }
      // The branch joint sits on j (OFFSET zero) and carries c.
      lines.push(`${pad}\tJOINT ${branchName(names[j], names[c])}`, `${pad}\t{`, `${pad}\t\tOFFSET ${vec([0, 0, 0], 0)}`, `${pad}\t\tCHANNELS 3 ${ROTATIONS}`);
      columns.push([c, true]);
      writeJoint(c, depth + 2);
      lines.push(`${pad}\t}`);
    }
    if (kids.length === 0) {
      lines.push(`${pad}\tEnd Site`, `${pad}\t{`, `${pad}\t\tOFFSET ${vec(endSite(bones.offsets, j), 0)}`, `${pad}\t}`);
    }
    lines.push(`${pad}}`);
  };
  writeJoint(skeleton.root, 0);

  lines.push('MOTION', `Frames: ${frames}`, `Frame Time: ${(1 / fps).toFixed(8)}`);
  const q = new Quaternion();
  const matrix = new Matrix4();
  for (let f = 0; f < frames; f++) {
    const values = [vec(joints, (f * n + skeleton.root) * 3)];
    for (const [j, branch] of columns) {
      const [z, x, y] = eulerZXY(q.fromArray(branch ? bones.branchRotations : bones.rotations, (f * n + j) * 4), matrix);
      values.push(`${num(z)} ${num(x)} ${num(y)}`);
    }
    lines.push(values.join(' '));
  }
  return lines.join('\n') + '\n';
}

/** A leaf's End Site: continues its incoming bone, so importers draw a bone for it. */
function endSite(offsets: Float64Array, j: number): number[] {
  const incoming = [offsets[j * 3], offsets[j * 3 + 1], offsets[j * 3 + 2]];
  const length = Math.hypot(...incoming);
  if (length < 1e-6) return [0, MIN_END_SITE_M, 0];
  const scale = Math.max(END_SITE_FRACTION * length, MIN_END_SITE_M) / length;
  return incoming.map((v) => v * scale);
}

/** Joint names with whitespace replaced, since BVH tokens are whitespace-separated. */
export function bvhNames(skeleton: SkeletonTopology): string[] {
  return skeleton.spec.jointNames.map((name) => name.trim().replace(/\s+/g, '_'));
}
