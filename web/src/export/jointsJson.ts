/**
 * Joint positions as JSON: the contract's flat (frames, J, 3) layout plus the skeleton
 * and frame rate, so a file stands alone (Python tools, re-loading in the viewer).
 */
import type { JointArray } from '../render/boneSolver';
import type { MotionSpec } from '../render/motionSpec';

export const JOINTS_JSON_FORMAT = 'mlct-joints';
export const JOINTS_JSON_VERSION = 1;
/** Micrometres: below float32 resolution at human scale, and it keeps files short. */
const DECIMALS = 6;

export type JointsMetadata = Readonly<Record<string, string | number | boolean>>;

export interface JointsDocument {
  readonly format: typeof JOINTS_JSON_FORMAT;
  readonly version: typeof JOINTS_JSON_VERSION;
  readonly units: 'm';
  readonly up: '+Y';
  readonly forward: '+Z';
  readonly fps: number;
  readonly frames: number;
  readonly joint_names: readonly string[];
  readonly parents: readonly number[];
  /** (frames, J, 3) flat, metres. */
  readonly joints: readonly number[];
  /** Free-form context from the caller (prompt, seed, nfe, ...). */
  readonly meta: JointsMetadata;
}

/** JSON text of a motion; `metadata` is stored under "meta". */
export function exportJointsJSON(
  joints: JointArray, frames: number, fps: number, motionSpec: MotionSpec, metadata: JointsMetadata = {},
): string {
  const count = motionSpec.jointNames.length;
  if (joints.length !== frames * count * 3) {
    throw new Error(`exportJointsJSON: expected ${frames}*${count}*3 = ${frames * count * 3} values, got ${joints.length}`);
  }
  const scale = 10 ** DECIMALS;
  const document: JointsDocument = {
    format: JOINTS_JSON_FORMAT, version: JOINTS_JSON_VERSION, units: 'm', up: '+Y', forward: '+Z',
    fps, frames, joint_names: [...motionSpec.jointNames], parents: [...motionSpec.parents],
    joints: Array.from(joints, (v) => Math.round(v * scale) / scale),
    meta: { ...metadata },
  };
  return JSON.stringify(document);
}

/** Reads text written by exportJointsJSON; throws saying what is wrong. */
export function parseJointsJSON(text: string): { joints: Float32Array; frames: number; fps: number; jointNames: string[]; parents: number[]; meta: JointsMetadata } {
  const doc = JSON.parse(text) as Partial<JointsDocument>;
  if (doc.format !== JOINTS_JSON_FORMAT) throw new Error(`parseJointsJSON: format is ${String(doc.format)}, expected ${JOINTS_JSON_FORMAT}`);
  if (doc.version !== JOINTS_JSON_VERSION) throw new Error(`parseJointsJSON: version ${String(doc.version)} is not supported (expected ${JOINTS_JSON_VERSION})`);
  const { fps, frames, joint_names: jointNames, parents, joints } = doc;
  if (typeof fps !== 'number' || typeof frames !== 'number' || !Array.isArray(jointNames) || !Array.isArray(parents) || !Array.isArray(joints)) {
    throw new Error('parseJointsJSON: fps, frames, joint_names, parents and joints are required');
  }
  if (joints.length !== frames * jointNames.length * 3) {
    throw new Error(`parseJointsJSON: ${joints.length} joint values for ${frames} frames of ${jointNames.length} joints`);
  }
  return { joints: Float32Array.from(joints), frames, fps, jointNames: [...jointNames], parents: [...parents], meta: { ...(doc.meta ?? {}) } };
}
