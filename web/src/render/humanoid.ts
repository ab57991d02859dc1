/**
 * The skinned humanoid: one Bone per joint (named after it), bound to the capsule body.
 * The bones and the mesh share a Group so that exporters and the animation system find
 * bones by name under one root.
 */
import {
  Bone, Group, MeshStandardMaterial, PropertyBinding, Skeleton, SkinnedMesh, type Material,
} from 'three';
import { bindPositions } from './bindPose';
import { humanoidGeometry } from './humanoidGeometry';
import type { SkeletonTopology } from './motionSpec';

/** A warm grey, so the body stands apart from the blue strobe ghosts and the grey floor. */
const BODY_COLOUR = 0xd9b8a0;

export interface Humanoid {
  /** Holds the root bone and the mesh; add this to the scene. */
  readonly group: Group;
  readonly mesh: SkinnedMesh;
  /** bones[j] drives joint j. */
  readonly bones: readonly Bone[];
}

/** Bone name of each joint: the joint name, made safe for animation track paths. */
export function boneNames(skeleton: SkeletonTopology): string[] {
  return skeleton.spec.jointNames.map((name) => PropertyBinding.sanitizeNodeName(name));
}

/** The body's material; a viewer keeps one for all its motions (see disposeHumanoid). */
export function createBodyMaterial(): MeshStandardMaterial {
  return new MeshStandardMaterial({ color: BODY_COLOUR, roughness: 0.6, metalness: 0.0 });
}

/** Builds bones at the bind offsets ((J, 3) local translations, rotations identity) and binds the body. */
export function buildHumanoid(
  skeleton: SkeletonTopology,
  offsets: Float64Array,
  material: Material = createBodyMaterial(),
): Humanoid {
  const names = boneNames(skeleton);
  const bones = names.map((name, j) => {
    const bone = new Bone();
    bone.name = name;
    bone.position.fromArray(offsets, j * 3);
    return bone;
  });
  skeleton.spec.parents.forEach((p, j) => {
    if (p !== -1) bones[p].add(bones[j]);
  });

  const mesh = new SkinnedMesh(humanoidGeometry(skeleton, bindPositions(skeleton, offsets)), material);
  mesh.name = 'body';
  mesh.castShadow = true;
  mesh.receiveShadow = true;
  // The bounding sphere is the bind pose's; a walking body leaves it, so never cull.
  mesh.frustumCulled = false;

  const group = new Group();
  group.name = 'humanoid';
  group.add(bones[skeleton.root], mesh);
  group.updateMatrixWorld(true);
  mesh.bind(new Skeleton(bones));
  return { group, mesh, bones };
}

/**
 * Frees the GPU resources of a humanoid built by buildHumanoid. keepMaterial: the material
 * goes on to the next body. Disposing it would make three.js delete its compiled shader
 * program when no other material uses it, and the next body's first frame would compile and
 * link it again (measured: 15-70 ms of main thread on a CPU rasteriser).
 */
export function disposeHumanoid(humanoid: Humanoid, keepMaterial = false): void {
  humanoid.group.removeFromParent();
  humanoid.mesh.geometry.dispose();
  humanoid.mesh.skeleton.dispose();
  if (keepMaterial) return;
  const materials = Array.isArray(humanoid.mesh.material) ? humanoid.mesh.material : [humanoid.mesh.material];
  materials.forEach((m) => m.dispose());
}
