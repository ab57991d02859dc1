/**
 * Strobe view: stick figures of the motion at evenly spaced frames, shaded from light
 * (start) to dark (end), as motion-generation papers draw a motion in one picture.
 * Built from the generated joint positions directly (no solver), as instanced
 * cylinders and spheres so all ghosts cost two draw calls.
 */
import {
  Color, CylinderGeometry, Group, InstancedMesh, Matrix4, MeshStandardMaterial, Quaternion, SphereGeometry, Vector3,
} from 'three';
import type { JointArray } from './boneSolver';
import type { SkeletonTopology } from './motionSpec';

export const DEFAULT_STROBE_COUNT = 10;
/** Stick radii in metres: thin enough that overlapping ghosts stay readable. */
const BONE_RADIUS_M = 0.012;
const JOINT_RADIUS_M = 0.02;
/** Lightness of the first and last ghost (HSL); one hue so only time changes the shade. */
const FIRST_LIGHTNESS = 0.82;
const LAST_LIGHTNESS = 0.18;
const HUE = 0.6;
const SATURATION = 0.45;

/** `count` frame indices spread evenly from the first frame to the last, without repeats. */
export function strobeFrames(frames: number, count: number): number[] {
  if (frames < 1 || count < 1) return [];
  if (count === 1 || frames === 1) return [0];
  const picked = Array.from({ length: count }, (_, i) => Math.round((i * (frames - 1)) / (count - 1)));
  return [...new Set(picked)];
}

/** Colour of ghost i of n: light for early poses, dark for late ones. */
export function strobeShade(i: number, n: number, out = new Color()): Color {
  const s = n <= 1 ? 1 : i / (n - 1);
  return out.setHSL(HUE, SATURATION, FIRST_LIGHTNESS + (LAST_LIGHTNESS - FIRST_LIGHTNESS) * s);
}

const Y_AXIS = new Vector3(0, 1, 0);

/** Matrix placing a unit cylinder (radius 1, height 1 along Y, centred) between a and b. */
export function segmentMatrix(a: Vector3, b: Vector3, radius: number, out = new Matrix4()): Matrix4 {
  const axis = new Vector3().subVectors(b, a);
  const length = axis.length();
  const rotation = length > 0 ? new Quaternion().setFromUnitVectors(Y_AXIS, axis.divideScalar(length)) : new Quaternion();
  const middle = new Vector3().addVectors(a, b).multiplyScalar(0.5);
  return out.compose(middle, rotation, new Vector3(radius, length, radius));
}

/** Ghost stick figures of `joints` ((frames, J, 3) flat) at `count` evenly spaced frames. */
export function buildStrobe(
  skeleton: SkeletonTopology,
  joints: JointArray,
  frames: number,
  count = DEFAULT_STROBE_COUNT,
  material: MeshStandardMaterial = createStrobeMaterial(),
): Group {
  const picked = strobeFrames(frames, count);
  const n = skeleton.jointCount;
  const boneCount = n - 1;
  const sticks = new InstancedMesh(new CylinderGeometry(1, 1, 1, 8), material, picked.length * boneCount);
  const balls = new InstancedMesh(new SphereGeometry(1, 10, 8), material, picked.length * n);
  const a = new Vector3();
  const b = new Vector3();
  const matrix = new Matrix4();
  const colour = new Color();
  picked.forEach((frame, ghost) => {
    strobeShade(ghost, picked.length, colour);
    let stick = ghost * boneCount;
    for (let j = 0; j < n; j++) {
      a.fromArray(joints, (frame * n + j) * 3);
      balls.setMatrixAt(ghost * n + j, matrix.makeScale(JOINT_RADIUS_M, JOINT_RADIUS_M, JOINT_RADIUS_M).setPosition(a));
      balls.setColorAt(ghost * n + j, colour);
      const p = skeleton.spec.parents[j];
      if (p === -1) continue;
      b.fromArray(joints, (frame * n + p) * 3);
      sticks.setMatrixAt(stick, segmentMatrix(b, a, BONE_RADIUS_M, matrix));
      sticks.setColorAt(stick, colour);
      stick++;
    }
  });
  for (const mesh of [sticks, balls]) {
    mesh.castShadow = true;
    mesh.instanceMatrix.needsUpdate = true;
    if (mesh.instanceColor) mesh.instanceColor.needsUpdate = true;
    mesh.computeBoundingSphere();
  }
  const group = new Group();
  group.name = 'strobe';
  group.add(sticks, balls);
  return group;
}

/** The ghosts' material (colours are per instance); a viewer keeps one for all its strobes. */
export function createStrobeMaterial(): MeshStandardMaterial {
  return new MeshStandardMaterial({ roughness: 0.7 });
}

/** Frees what buildStrobe allocated; keepMaterial: the material goes on to the next strobe (see disposeHumanoid). */
export function disposeStrobe(strobe: Group, keepMaterial = false): void {
  strobe.removeFromParent();
  for (const child of strobe.children) {
    if (child instanceof InstancedMesh) {
      child.geometry.dispose();
      if (!keepMaterial) (child.material as MeshStandardMaterial).dispose();
      child.dispose();
    }
  }
}
