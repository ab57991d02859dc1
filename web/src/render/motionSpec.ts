/**
 * The skeleton description the viewer and exporters share: read from the manifest's
 * `motion` section (CONTRACT.md), checked once, then treated as immutable.
 */

/** What the manifest's `motion` section says about the skeleton, in camelCase. */
export interface MotionSpec {
  /** One name per joint, in the joint order of the motion arrays. */
  readonly jointNames: readonly string[];
  /** Parent joint index per joint; -1 for the root (exactly one root). */
  readonly parents: readonly number[];
  /** (J, 3) rest pose joint positions, metres, Y up, facing +Z. */
  readonly restPose: readonly (readonly number[])[];
  /** Frames per second of the motion arrays. */
  readonly fps: number;
}

/** A checked skeleton with the derived tables every consumer needs. */
export interface SkeletonTopology {
  readonly spec: MotionSpec;
  readonly jointCount: number;
  readonly root: number;
  /** Children of each joint, in joint order. */
  readonly children: readonly (readonly number[])[];
  /** Joints ordered so that every parent comes before its children. */
  readonly order: readonly number[];
  /** Joints in depth-first order from the root (the order BVH files list them). */
  readonly depthFirst: readonly number[];
}

/** Checks the spec and derives children and traversal orders; throws with a reason. */
export function checkMotionSpec(spec: MotionSpec): SkeletonTopology {
  const jointCount = spec.jointNames.length;
  if (jointCount === 0) throw new Error('motion spec: jointNames is empty');
  if (spec.parents.length !== jointCount) {
    throw new Error(`motion spec: ${spec.parents.length} parents for ${jointCount} joints`);
  }
  if (spec.restPose.length !== jointCount || spec.restPose.some((p) => p.length !== 3)) {
    throw new Error(`motion spec: restPose must be ${jointCount} rows of [x, y, z]`);
  }
  if (!(spec.fps > 0)) throw new Error(`motion spec: fps must be positive, got ${spec.fps}`);
  if (new Set(spec.jointNames).size !== jointCount) {
    throw new Error('motion spec: joint names must be unique (bones are found by name)');
  }

  const roots = spec.parents.flatMap((p, j) => (p === -1 ? [j] : []));
  if (roots.length !== 1) throw new Error(`motion spec: expected one root, found ${roots.length}`);
  const children: number[][] = Array.from({ length: jointCount }, () => []);
  spec.parents.forEach((p, j) => {
    if (p === -1) return;
    if (!Number.isInteger(p) || p < 0 || p >= jointCount || p === j) {
      throw new Error(`motion spec: joint ${j} has invalid parent ${p}`);
    }
    children[p].push(j);
  });

  const root = roots[0];
  const depthFirst: number[] = [];
  const visit = (j: number): void => {
    depthFirst.push(j);
    for (const c of children[j]) visit(c);
  };
  visit(root);
  // A joint never reached from the root sits on a parent cycle.
  if (depthFirst.length !== jointCount) throw new Error('motion spec: parents contain a cycle');

  // Breadth-first order also puts parents first and keeps sibling order stable.
  const order: number[] = [root];
  for (let i = 0; i < order.length; i++) order.push(...children[order[i]]);

  return { spec, jointCount, root, children, order, depthFirst };
}

/** Rest offset of each joint from its parent (the root's is its rest position), (J, 3). */
export function restOffsets(skeleton: SkeletonTopology): Float64Array {
  const { spec, jointCount } = skeleton;
  const offsets = new Float64Array(jointCount * 3);
  for (let j = 0; j < jointCount; j++) {
    const p = spec.parents[j];
    for (let k = 0; k < 3; k++) {
      offsets[j * 3 + k] = spec.restPose[j][k] - (p === -1 ? 0 : spec.restPose[p][k]);
    }
  }
  return offsets;
}
