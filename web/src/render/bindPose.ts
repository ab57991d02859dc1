/**
 * The bind skeleton of a motion: the rest pose's directions with the motion's own
 * bone lengths. The mesh is built on it (so limbs fit the generated body) and BVH
 * writes it as the joint OFFSETs (BVH offsets cannot change per frame).
 */
import type { SolvedMotion } from './boneSolver';
import type { SkeletonTopology } from './motionSpec';

/**
 * (J, 3) bind offsets: per joint, the per-component median over frames of its solved
 * local translation. The median ignores the odd frame where a generated bone stretches.
 * The root is placed at x = z = 0 at the height that puts the lowest joint on the floor.
 */
export function bindOffsets(skeleton: SkeletonTopology, solved: SolvedMotion): Float64Array {
  const n = skeleton.jointCount;
  const offsets = new Float64Array(n * 3);
  const column = new Float64Array(solved.frames);
  for (let j = 0; j < n; j++) {
    for (let k = 0; k < 3; k++) {
      for (let f = 0; f < solved.frames; f++) column[f] = solved.translations[(f * n + j) * 3 + k];
      offsets[j * 3 + k] = median(column);
    }
  }
  return standOnFloor(skeleton, offsets);
}

/** Moves the root of `offsets` to x = z = 0 and a height where its lowest joint touches y = 0. */
export function standOnFloor(skeleton: SkeletonTopology, offsets: Float64Array): Float64Array {
  const out = Float64Array.from(offsets);
  const root = skeleton.root;
  out[root * 3] = 0;
  out[root * 3 + 1] = 0;
  out[root * 3 + 2] = 0;
  const heights = bindPositions(skeleton, out).filter((_, i) => i % 3 === 1);
  out[root * 3 + 1] = -Math.min(...heights);
  return out;
}

/** (J, 3) world positions of the bind pose: with identity rotations they are summed offsets. */
export function bindPositions(skeleton: SkeletonTopology, offsets: Float64Array): Float64Array {
  const positions = new Float64Array(offsets.length);
  for (const j of skeleton.order) {
    const p = skeleton.spec.parents[j];
    for (let k = 0; k < 3; k++) {
      positions[j * 3 + k] = offsets[j * 3 + k] + (p === -1 ? 0 : positions[p * 3 + k]);
    }
  }
  return positions;
}

/** The median, as numpy's: the mean of the two middle values for an even count. */
export function median(values: Float64Array): number {
  const sorted = Float64Array.from(values).sort();
  const mid = sorted.length >> 1;
  return sorted.length % 2 === 1 ? sorted[mid] : 0.5 * (sorted[mid - 1] + sorted[mid]);
}
