/**
 * The motion viewer: a skinned humanoid on a lit floor, driven by generated joints.
 * One animate() loop (renderer.setAnimationLoop) reads the Timer's delta, advances the
 * playback state, poses the bones between motion frames and renders.
 * Never imports the inference runtime: it only receives joint arrays.
 */
import { Timer, Vector3, type AnimationClip, type Group, type SkinnedMesh } from 'three';
import { buildAnimationClip } from './animationClip';
import { bindOffsets, standOnFloor } from './bindPose';
import { solveMotion, type SolvedMotion } from './boneSolver';
import { followRoot, frameBounds, motionBounds } from './cameraRig';
import { boneNames, buildHumanoid, disposeHumanoid, type Humanoid } from './humanoid';
import { checkMotionSpec, restOffsets, type MotionSpec, type SkeletonTopology } from './motionSpec';
import * as playback from './playback';
import { applyPose } from './poseSampler';
import { createStage, fitShadow, type Stage } from './stage';
import { buildStrobe, disposeStrobe } from './strobe';

/**
 * A longer gap between frames (main thread blocked, e.g. by model loading) is played as
 * this much instead of jumping ahead. Hidden tabs are handled by Timer.connect(document).
 */
const MAX_FRAME_DELTA_S = 0.25;

/** What onFrame listeners receive after each rendered frame. */
export interface FrameInfo {
  readonly time_s: number;
  readonly duration_s: number;
  /** Fractional motion frame shown, time_s * fps. */
  readonly frame: number;
  readonly playing: boolean;
}

/** A motion as the viewer holds it (its own copy). */
export interface MotionData {
  /** (frames, J, 3) flat, metres. */
  readonly joints: Float32Array;
  readonly frames: number;
  readonly fps: number;
}

export interface Viewer {
  /** Shows a new motion from its first frame; play/pause, speed and loop carry over. `joints` is copied. */
  setMotion(joints: Float32Array, frames: number, fps: number): void;
  play(): void;
  pause(): void;
  /** Scrubs to `time_s` seconds (clamped to the motion). */
  setTime(time_s: number): void;
  setSpeed(speed: number): void;
  setLoop(loop: boolean): void;
  setStrobe(enabled: boolean): void;
  setFollowRoot(enabled: boolean): void;
  /** Calls `listener` after every rendered frame; returns the function that unsubscribes it. */
  onFrame(listener: (info: FrameInfo) => void): () => void;
  getPlayback(): playback.PlaybackState;
  getMotion(): MotionData | null;
  getSpec(): MotionSpec;
  getSkinnedMesh(): SkinnedMesh;
  /** The solved motion as bone tracks, or null before the first setMotion. */
  getAnimationClip(): AnimationClip | null;
  dispose(): void;
}

/** Motion-dependent parts, rebuilt together by setMotion. */
interface Loaded {
  readonly motion: MotionData;
  readonly solved: SolvedMotion;
  readonly clip: AnimationClip;
  readonly strobe: Group;
}

export function createViewer(container: HTMLElement, motionSpec: MotionSpec): Viewer {
  const skeleton = checkMotionSpec(motionSpec);
  const stage = createStage(container);
  let humanoid = addHumanoid(stage, skeleton, standOnFloor(skeleton, restOffsets(skeleton)));
  let loaded: Loaded | null = null;
  let state = playback.initialPlayback(0);
  let strobeOn = false;
  let followOn = false;
  let disposed = false;
  const listeners = new Set<(info: FrameInfo) => void>();
  const timer = new Timer();
  timer.connect(document);

  const animate = (timestamp: number) => {
    timer.update(timestamp);
    state = playback.advance(state, Math.min(timer.getDelta(), MAX_FRAME_DELTA_S));
    if (loaded) {
      applyPose(loaded.solved, state.time_s, humanoid.bones);
      if (followOn) {
        const root = humanoid.bones[skeleton.root].position;
        followRoot(stage.camera, stage.controls.target, root.x, root.z);
      }
    }
    stage.controls.update();
    stage.render();
    const fps = loaded ? loaded.motion.fps : motionSpec.fps;
    const info: FrameInfo = { time_s: state.time_s, duration_s: state.duration_s, frame: state.time_s * fps, playing: state.playing };
    listeners.forEach((listener) => listener(info));
  };
  stage.renderer.setAnimationLoop(animate);

  const alive = () => {
    if (disposed) throw new Error('viewer: used after dispose()');
  };

  return {
    setMotion(joints, frames, fps) {
      alive();
      const motion: MotionData = { joints: Float32Array.from(joints), frames, fps };
      const solved = solveMotion(skeleton, motion.joints, frames, fps);
      disposeHumanoid(humanoid);
      humanoid = addHumanoid(stage, skeleton, bindOffsets(skeleton, solved));
      if (loaded) disposeStrobe(loaded.strobe);
      const strobe = buildStrobe(skeleton, motion.joints, frames);
      strobe.visible = strobeOn;
      stage.scene.add(strobe);
      loaded = { motion, solved, clip: buildAnimationClip(solved, boneNames(skeleton)), strobe };
      state = { ...playback.initialPlayback((frames - 1) / fps), playing: state.playing, speed: state.speed, loop: state.loop };
      applyPose(solved, 0, humanoid.bones);

      const bounds = motionBounds(motion.joints);
      const centre = bounds.getCenter(new Vector3());
      // One metre of margin so shadows of limbs reaching past the joints' box stay inside.
      fitShadow(stage.sun, centre.x, centre.z, bounds.getSize(new Vector3()).length() / 2 + 1);
      if (!followOn) frameBounds(stage.camera, stage.controls.target, bounds);
    },
    play() { alive(); state = playback.play(state); },
    pause() { alive(); state = playback.pause(state); },
    setTime(time_s) { alive(); state = playback.seek(state, time_s); },
    setSpeed(speed) { alive(); state = playback.setSpeed(state, speed); },
    setLoop(loop) { alive(); state = playback.setLoop(state, loop); },
    setStrobe(enabled) {
      alive();
      strobeOn = enabled;
      if (loaded) loaded.strobe.visible = enabled;
    },
    setFollowRoot(enabled) { alive(); followOn = enabled; },
    onFrame(listener) {
      alive();
      listeners.add(listener);
      return () => listeners.delete(listener);
    },
    getPlayback: () => state,
    getMotion: () => loaded?.motion ?? null,
    getSpec: () => motionSpec,
    getSkinnedMesh: () => humanoid.mesh,
    getAnimationClip: () => loaded?.clip ?? null,
    dispose() {
      if (disposed) return;
      disposed = true;
      stage.renderer.setAnimationLoop(null);
      listeners.clear();
      timer.dispose();
      disposeHumanoid(humanoid);
      if (loaded) disposeStrobe(loaded.strobe);
      stage.dispose();
    },
  };
}

function addHumanoid(stage: Stage, skeleton: SkeletonTopology, offsets: Float64Array): Humanoid {
  const humanoid = buildHumanoid(skeleton, offsets);
  stage.scene.add(humanoid.group);
  return humanoid;
}

