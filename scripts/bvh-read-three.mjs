// Reads BVH files with three.js's BVHLoader as it comes (no options, no correction) and prints,
// per file, the world position of each named joint at every frame: what a three.js user sees.
// `node scripts/bvh-read-three.mjs request.json`: {"names": [...], "fps": 20, "files": [...]} ->
// stdout {"FILE": (frames, names, 3) nested lists}. Used by `mlct bench bvh` (mlct/motion_io/bvh_bench.py).
import { readFileSync } from 'node:fs';
import { AnimationMixer, LoopOnce, Vector3 } from 'three';
import { BVHLoader } from 'three/examples/jsm/loaders/BVHLoader.js';

const request = JSON.parse(readFileSync(process.argv[2], 'utf8'));
const out = {};
for (const file of request.files) {
  const { skeleton, clip } = new BVHLoader().parse(readFileSync(file, 'utf8'));
  const bones = request.names.map((name) => {
    const bone = skeleton.getBoneByName(name);
    if (!bone) throw new Error(`${file}: no joint ${name}`);
    return bone;
  });
  const root = skeleton.bones[0];
  const mixer = new AnimationMixer(root);
  const action = mixer.clipAction(clip);
  action.setLoop(LoopOnce, 1); // the last key is shown, not wrapped to frame 0
  action.clampWhenFinished = true;
  action.play();
  const frames = Math.round(clip.duration * request.fps) + 1;
  const p = new Vector3();
  out[file] = Array.from({ length: frames }, (_, f) => {
    action.time = f / request.fps;
    mixer.update(0);
    root.updateMatrixWorld(true);
    return bones.map((bone) => bone.getWorldPosition(p).toArray());
  });
}
process.stdout.write(JSON.stringify(out));
