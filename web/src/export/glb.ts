/**
 * GLB export of the viewer's skinned humanoid with its motion, for Blender and other
 * glTF tools. The bones are written in their bind pose and the motion as one glTF
 * animation of per-bone rotation and translation channels (the solver's clip).
 */
import { Bone, type AnimationClip, type SkinnedMesh } from 'three';
import { GLTFExporter } from 'three/examples/jsm/exporters/GLTFExporter.js';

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

  // Export the bind pose as the nodes' rest transforms, then give the live pose back.
  const bones = mesh.skeleton.bones;
  const saved = bones.map((b) => ({ p: b.position.clone(), q: b.quaternion.clone(), s: b.scale.clone() }));
  mesh.parent?.updateMatrixWorld(true);
  mesh.skeleton.pose();
  try {
    // Bones and mesh as two root nodes: glTF ignores a skinned mesh node's parents, and the
    // validator warns about one that has them. The clip's tracks resolve under the root bone.
    const result = await new GLTFExporter().parseAsync([rootBone, mesh], {
      binary: true, animations: [[clip], []], onlyVisible: false,
    });
    if (!(result instanceof ArrayBuffer)) throw new Error('exportGLB: exporter returned JSON, expected binary');
    return result;
  } finally {
    bones.forEach((b, i) => {
      b.position.copy(saved[i].p);
      b.quaternion.copy(saved[i].q);
      b.scale.copy(saved[i].s);
    });
  }
}
