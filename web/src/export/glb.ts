/**
 * GLB export of the viewer's skinned humanoid with its motion, for Blender and other
 * glTF tools. The bones are written in their bind pose, each turned so that its +Y axis
 * runs along the bone (boneFrames.ts: Blender's default glTF import then shows a proper
 * rig), and the motion as one glTF animation with a rotation and a translation channel
 * per bone: the solver's clip, whose translations carry the generated bone lengths, so
 * the file reproduces the joints exactly. `mlct generate --out x.glb` writes the same
 * node transforms (tests/vectors/motion_export.json).
 */
import {
  AnimationClip, Bone, Group, KeyframeTrack, PropertyBinding, Quaternion, QuaternionKeyframeTrack, Skeleton,
  SkinnedMesh, Vector3, VectorKeyframeTrack,
} from 'three';
import { GLTFExporter } from 'three/examples/jsm/exporters/GLTFExporter.js';
import { boneDirections, boneFrame } from './boneFrames';

/** What exportGLB needs; the Viewer provides it. */
export interface GlbSource {
  getSkinnedMesh(): SkinnedMesh;
  getAnimationClip(): AnimationClip | null;
}

/** Binary glTF 2.0 of the humanoid and its animation. Rejects when no motion is loaded. */
export async function exportGLB(source: GlbSource): Promise<ArrayBuffer> {
  const clip = source.getAnimationClip();
  if (!clip) throw new Error('exportGLB: no motion loaded; call setMotion first');
  const mesh = source.getSkinnedMesh();
  const rootBone = mesh.skeleton.bones.find((b) => !(b.parent instanceof Bone));
  if (!rootBone || rootBone.parent !== mesh.parent) {
    throw new Error('exportGLB: the skeleton root bone and the mesh must share one parent');
  }

  // Read the bind pose from the live skeleton, then give the live pose back.
  const bones = mesh.skeleton.bones;
  const saved = bones.map((b) => ({ p: b.position.clone(), q: b.quaternion.clone(), s: b.scale.clone() }));
  mesh.parent?.updateMatrixWorld(true);
  mesh.skeleton.pose();
  let rig: AlignedRig;
  try {
    rig = alignedRig(mesh, clip);
  } finally {
    bones.forEach((b, i) => {
      b.position.copy(saved[i].p);
      b.quaternion.copy(saved[i].q);
      b.scale.copy(saved[i].s);
    });
  }
  // Bones and mesh as two root nodes: glTF ignores a skinned mesh node's parents, and the
  // validator warns about one that has them. The clip's tracks resolve under the root bone.
  const result = await new GLTFExporter().parseAsync([rig.root, rig.mesh], {
    binary: true, animations: [[rig.clip], []], onlyVisible: false,
  });
  if (!(result instanceof ArrayBuffer)) throw new Error('exportGLB: exporter returned JSON, expected binary');
  return result;
}

interface AlignedRig {
  readonly root: Bone;
  readonly mesh: SkinnedMesh;
  readonly clip: AnimationClip;
}

/**
 * A copy of the skeleton (in its bind pose) whose bone j is turned by K_j = W0_j^-1 C_j,
 * W0_j its bind world rotation and C_j its bone frame, and the clip re-expressed for it:
 * world transforms become W_j K_j, so local rotations K_p^-1 L_j K_j and translations
 * K_p^-1 t_j; joint positions do not change. The mesh shares geometry and material.
 */
function alignedRig(mesh: SkinnedMesh, clip: AnimationClip): AlignedRig {
  const bones = mesh.skeleton.bones;
  const index = new Map(bones.map((b, j) => [b, j]));
  const parents = bones.map((b) => (b.parent instanceof Bone ? index.get(b.parent) ?? -1 : -1));
  // Bind world transforms relative to the root bone's parent, parents before children.
  const world = bones.map(() => new Quaternion());
  const positions = new Float64Array(bones.length * 3);
  const order = bindOrder(parents);
  for (const j of order) {
    const p = parents[j];
    const position = bones[j].position.clone();
    if (p === -1) world[j].copy(bones[j].quaternion);
    else {
      position.applyQuaternion(world[p]).add(new Vector3().fromArray(positions, p * 3));
      world[j].multiplyQuaternions(world[p], bones[j].quaternion);
    }
    position.toArray(positions, j * 3);
  }
  const turn = boneDirections(parents, positions).map((d, j) => world[j].clone().invert().multiply(boneFrame(d)));
  const parentInverse = parents.map((p) => (p === -1 ? new Quaternion() : turn[p].clone().invert()));

  const aligned = bones.map((b, j) => {
    const bone = new Bone();
    bone.name = b.name;
    bone.position.copy(b.position).applyQuaternion(parentInverse[j]);
    bone.quaternion.copy(parentInverse[j]).multiply(b.quaternion).multiply(turn[j]);
    return bone;
  });
  parents.forEach((p, j) => { if (p !== -1) aligned[p].add(aligned[j]); });
  const root = aligned[parents.indexOf(-1)];
  const copy = new SkinnedMesh(mesh.geometry, mesh.material);
  copy.name = mesh.name;
  copy.position.copy(mesh.position);
  copy.quaternion.copy(mesh.quaternion);
  copy.scale.copy(mesh.scale);
  const group = new Group();
  group.add(root, copy);
  group.updateMatrixWorld(true);
  copy.bind(new Skeleton(aligned));

  const byName = new Map(bones.map((b, j) => [b.name, j]));
  const tracks = clip.tracks.map((track) => alignTrack(track, byName, turn, parentInverse));
  return { root, mesh: copy, clip: new AnimationClip(clip.name, clip.duration, tracks) };
}

/** Joints with every parent before its children. */
function bindOrder(parents: readonly number[]): number[] {
  const order = parents.flatMap((p, j) => (p === -1 ? [j] : []));
  for (let i = 0; i < order.length; i++) parents.forEach((p, j) => { if (p === order[i]) order.push(j); });
  return order;
}

/** One clip track for the aligned bones: rotations K_p^-1 q K_j, translations K_p^-1 t. */
function alignTrack(
  track: KeyframeTrack, byName: ReadonlyMap<string, number>, turn: readonly Quaternion[], parentInverse: readonly Quaternion[],
): KeyframeTrack {
  const { nodeName, propertyName } = PropertyBinding.parseTrackName(track.name);
  const j = byName.get(nodeName);
  if (j === undefined) return track.clone();
  const values = Float32Array.from(track.values);
  if (propertyName === 'quaternion') {
    const q = new Quaternion();
    for (let i = 0; i < values.length; i += 4) {
      q.fromArray(values, i).premultiply(parentInverse[j]).multiply(turn[j]).normalize().toArray(values, i);
    }
    return new QuaternionKeyframeTrack(track.name, track.times, values);
  }
  if (propertyName === 'position') {
    const v = new Vector3();
    for (let i = 0; i < values.length; i += 3) v.fromArray(values, i).applyQuaternion(parentInverse[j]).toArray(values, i);
    return new VectorKeyframeTrack(track.name, track.times, values);
  }
  return track.clone();
}
