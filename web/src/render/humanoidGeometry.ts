/**
 * A capsule mannequin: one capsule per bone segment (joint -> child), spheres and
 * stubs at the ends, merged into one geometry skinned rigidly to the owning bone.
 * Sizes come from the skeleton itself (stature, subtree sizes), not from joint names,
 * so any layout in the manifest gets a plausible body.
 */
import {
  BufferAttribute, BufferGeometry, CapsuleGeometry, Quaternion, SphereGeometry, Vector3,
} from 'three';
import { mergeGeometries } from 'three/examples/jsm/utils/BufferGeometryUtils.js';
import type { SkeletonTopology } from './motionSpec';

/** Proportions as fractions of stature (lowest to highest bind joint), chosen by eye. */
const LIMB_RADIUS_BASE = 0.02;
/** Extra radius for segments leading into a large part of the body (the spine carries 13 of 22 joints). */
const LIMB_RADIUS_SUBTREE = 0.05;
const HEAD_RADIUS = 0.065;
/** Hands and toes: a stub past the last joint, as long as this fraction of the segment before it. */
const END_STUB_FRACTION = 0.45;
const END_STUB_RADIUS_FRACTION = 0.8;
const MIN_SEGMENT_M = 1e-4;

const CAP_SEGMENTS = 6;
const RADIAL_SEGMENTS = 14;

const UP = new Vector3(0, 1, 0);

/** Skinned capsule body for `positions` ((J, 3) bind-pose world positions, metres). */
export function humanoidGeometry(skeleton: SkeletonTopology, positions: Float64Array): BufferGeometry {
  const at = (j: number) => new Vector3().fromArray(positions, j * 3);
  const heights = skeleton.order.map((j) => positions[j * 3 + 1]);
  const stature = Math.max(Math.max(...heights) - Math.min(...heights), MIN_SEGMENT_M);
  const subtree = subtreeSizes(skeleton);
  const radiusInto = (child: number) =>
    stature * (LIMB_RADIUS_BASE + LIMB_RADIUS_SUBTREE * Math.sqrt(subtree[child] / skeleton.jointCount));
  const head = topmostLeaf(skeleton, positions);

  const parts: BufferGeometry[] = [];
  for (let j = 0; j < skeleton.jointCount; j++) {
    for (const c of skeleton.children[j]) {
      const part = capsuleBetween(at(j), at(c), radiusInto(c));
      if (part) parts.push(skinTo(part, j));
    }
    const p = skeleton.spec.parents[j];
    if (skeleton.children[j].length > 0 || p === -1) continue;
    // A leaf joint: the head gets a sphere, hands and toes a stub along their last segment.
    const direction = at(j).sub(at(p));
    if (j === head) {
      const centre = at(j).addScaledVector(direction.normalize(), 0.3 * HEAD_RADIUS * stature);
      parts.push(skinTo(new SphereGeometry(HEAD_RADIUS * stature, 20, 14).translate(centre.x, centre.y, centre.z), j));
    } else {
      const end = at(j).addScaledVector(direction, END_STUB_FRACTION);
      const part = capsuleBetween(at(j), end, END_STUB_RADIUS_FRACTION * radiusInto(j));
      if (part) parts.push(skinTo(part, j));
    }
  }
  // The body is untextured: dropping UVs keeps exported files smaller and validator-clean.
  parts.forEach((part) => part.deleteAttribute('uv'));
  const merged = mergeGeometries(parts);
  parts.forEach((part) => part.dispose());
  if (!merged) throw new Error('humanoidGeometry: body parts have incompatible attributes');
  return merged;
}

/** A capsule whose axis runs from a to b (its caps reach past them by the radius), or null if a = b. */
function capsuleBetween(a: Vector3, b: Vector3, radius: number): BufferGeometry | null {
  const axis = new Vector3().subVectors(b, a);
  const length = axis.length();
  if (length < MIN_SEGMENT_M) return null;
  const geometry = new CapsuleGeometry(radius, length, CAP_SEGMENTS, RADIAL_SEGMENTS);
  geometry.applyQuaternion(new Quaternion().setFromUnitVectors(UP, axis.divideScalar(length)));
  const middle = new Vector3().addVectors(a, b).multiplyScalar(0.5);
  return geometry.translate(middle.x, middle.y, middle.z);
}

/** Gives every vertex of `geometry` full weight on bone `bone` (rigid skinning). */
function skinTo(geometry: BufferGeometry, bone: number): BufferGeometry {
  const count = geometry.getAttribute('position').count;
  const indices = new Uint16Array(count * 4);
  const weights = new Float32Array(count * 4);
  for (let v = 0; v < count; v++) {
    indices[v * 4] = bone;
    weights[v * 4] = 1;
  }
  geometry.setAttribute('skinIndex', new BufferAttribute(indices, 4));
  geometry.setAttribute('skinWeight', new BufferAttribute(weights, 4));
  return geometry;
}

/** Number of joints in each joint's subtree, itself included. */
function subtreeSizes(skeleton: SkeletonTopology): number[] {
  const sizes = new Array<number>(skeleton.jointCount).fill(1);
  for (const j of [...skeleton.order].reverse()) {
    const p = skeleton.spec.parents[j];
    if (p !== -1) sizes[p] += sizes[j];
  }
  return sizes;
}

/** The highest childless joint in the bind pose: the head for a standing human. */
function topmostLeaf(skeleton: SkeletonTopology, positions: Float64Array): number {
  let best = -1;
  for (let j = 0; j < skeleton.jointCount; j++) {
    if (skeleton.children[j].length > 0) continue;
    if (best === -1 || positions[j * 3 + 1] > positions[best * 3 + 1]) best = j;
  }
  return best;
}
