/**
 * The rest orientation of each exported bone: a frame whose +Y axis runs along the bone,
 * the bone axis of Blender's glTF importer, so that its default import draws every bone
 * pointing at its child. python/mlct/motion_io/skeleton_fit.py (bone_directions,
 * bone_frames) holds the same rules; tests/vectors/motion_export.json checks they agree.
 */
import { Matrix4, Quaternion, Vector3 } from 'three';

/** Bones shorter than this (metres) have no direction. */
const MIN_BONE_LENGTH_M = 1e-6;
/** Within 45 degrees of forward or backward (the feet), a bone's roll reference is up, not forward. */
const ROLL_SWITCH = Math.SQRT1_2;

/**
 * Unit direction of each bone in the bind pose, from (J, 3) world positions: to its child,
 * to the mean of its children where it has several (the rule of Blender's BVH importer),
 * along its incoming bone where it has none. A lone joint points up.
 */
export function boneDirections(parents: readonly number[], positions: ArrayLike<number>): Vector3[] {
  const at = (j: number) => new Vector3(positions[j * 3], positions[j * 3 + 1], positions[j * 3 + 2]);
  return parents.map((p, j) => {
    const kids = parents.flatMap((q, c) => (q === j ? [c] : []));
    let v = new Vector3();
    if (kids.length > 0) {
      kids.forEach((c) => v.add(at(c)));
      v.divideScalar(kids.length).sub(at(j));
    } else if (p !== -1) {
      v = at(j).sub(at(p));
    }
    return v.length() > MIN_BONE_LENGTH_M ? v.normalize() : new Vector3(0, 1, 0);
  });
}

/** World rotation whose +Y is `direction` (unit) and whose +Z leans forward (+Z), or up for bones near the Z axis. */
export function boneFrame(direction: Vector3, out = new Quaternion()): Quaternion {
  const y = direction.clone().normalize();
  const reference = Math.abs(y.z) < ROLL_SWITCH ? new Vector3(0, 0, 1) : new Vector3(0, 1, 0);
  const z = reference.addScaledVector(y, -reference.dot(y)).normalize();
  const x = new Vector3().crossVectors(y, z);
  return out.setFromRotationMatrix(new Matrix4().makeBasis(x, y, z));
}
