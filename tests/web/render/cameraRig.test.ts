import { describe, expect, it } from 'vitest';
import { PerspectiveCamera, Vector3 } from 'three';
import { followRoot, frameBounds, frameOfBounds, isLocomotion, LOCOMOTION_PATH_M, motionBounds, rootTravel, TARGET_HEIGHT_M } from '../../../web/src/render/cameraRig';

describe('cameraRig', () => {
  it('follow mode keeps the camera offset from the target while tracking the root', () => {
    const camera = new PerspectiveCamera();
    camera.position.set(3, 2, 4);
    const target = new Vector3(0, TARGET_HEIGHT_M, 0);
    const offset = camera.position.clone().sub(target);
    followRoot(camera, target, 1.5, -2);
    expect(target.toArray()).toEqual([1.5, TARGET_HEIGHT_M, -2]);
    expect(camera.position.clone().sub(target).distanceTo(offset)).toBeLessThan(1e-12);
  });

  it('frames the whole path: every corner of the bounds is inside the view', () => {
    const camera = new PerspectiveCamera(40, 1, 0.05, 100);
    camera.position.set(2.8, 1.7, 4.2);
    const target = new Vector3(0, 0.9, 0);
    const bounds = motionBounds(Float32Array.from([0, 0, 0, 0.5, 1.7, 6, -0.3, 0.1, 3]));
    expect(bounds.min.distanceTo(new Vector3(-0.3, 0, 0))).toBeLessThan(1e-6);
    expect(bounds.max.distanceTo(new Vector3(0.5, 1.7, 6))).toBeLessThan(1e-6);
    frameBounds(camera, target, bounds);
    camera.lookAt(target);
    camera.updateMatrixWorld();
    for (const x of [bounds.min.x, bounds.max.x]) for (const y of [bounds.min.y, bounds.max.y]) for (const z of [bounds.min.z, bounds.max.z]) {
      const ndc = new Vector3(x, y, z).project(camera);
      expect(Math.abs(ndc.x)).toBeLessThanOrEqual(1);
      expect(Math.abs(ndc.y)).toBeLessThanOrEqual(1);
    }
  });

  /** Two joints per frame: the root on a straight line along x (ending at `travel` m) and a hand above it. */
  const path = (travel: number, frames = 40) =>
    Float32Array.from({ length: frames * 6 }, (_, i) => {
      const f = Math.floor(i / 6);
      const x = 1 + (travel * f) / (frames - 1);
      return [x, 0.9, -2, x + 0.3, 1.5, -2][i % 6] as number;
    });

  it('calls a motion locomotion from how far its root travels horizontally, not its height or its hands', () => {
    expect(rootTravel(path(2.5), 40, 2)).toBeCloseTo(2.5, 5);
    expect(isLocomotion(path(2.5), 40, 2)).toBe(false);
    expect(isLocomotion(path(LOCOMOTION_PATH_M + 0.01), 40, 2)).toBe(true);
    // A jump in place: the root goes up 1 m and comes back, it travels nowhere.
    const jump = Float32Array.from({ length: 20 * 3 }, (_, i) => (i % 3 === 1 ? Math.sin((Math.floor(i / 3) / 19) * Math.PI) : 0));
    expect(isLocomotion(jump, 20, 1)).toBe(false);
  });

  it("frames one frame's body: the bounds of that frame's joints alone", () => {
    const box = frameOfBounds(path(8), 39, 2);
    expect(box.min.toArray().map((v) => +v.toFixed(5))).toEqual([9, 0.9, -2]);
    expect(box.max.toArray().map((v) => +v.toFixed(5))).toEqual([9.3, 1.5, -2]);
  });
});
