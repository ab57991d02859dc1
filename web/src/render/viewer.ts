/**
 * The motion viewer: a skinned humanoid on a lit floor, driven by generated joints.
 * One animate() step per display frame advances the playback state, poses the bones
 * between motion frames and renders, but frames are drawn on demand only: while playing,
 * while the camera moves, and once after any change. Without a GPU (SwiftShader renders on
 * the CPU) every frame costs about as much as a model call, so an idle scene must cost nothing.
 * Never imports the inference runtime: it only receives joint arrays.
 */
import { Vector3, type AnimationClip, type Group, type Material, type SkinnedMesh } from 'three';
import { buildAnimationClip } from './animationClip';
import { bindOffsets, standOnFloor } from './bindPose';
import { MotionSolver } from './boneSolver';
import { followRoot, frameBounds, frameOfBounds, isLocomotion, motionBounds } from './cameraRig';
import { boneNames, buildHumanoid, createBodyMaterial, disposeHumanoid, type Humanoid } from './humanoid';
import { checkMotionSpec, restOffsets, type MotionSpec, type SkeletonTopology } from './motionSpec';
import * as playback from './playback';
import { applyPose, frameBlend } from './poseSampler';
import { createStage, fitShadow, type Stage } from './stage';
import { buildStrobe, createStrobeMaterial, disposeStrobe } from './strobe';

/**
 * A longer gap between frames (main thread blocked, tab hidden) is played as this much
 * instead of jumping ahead.
 */
const MAX_FRAME_DELTA_S = 0.25;
/** Drawn frames whose main-thread time frameTimes() keeps. */
const FRAME_TIMES_KEPT = 240;

/** What onFrame listeners receive after each rendered frame. */
export interface FrameInfo {
  readonly time_s: number;
  readonly duration_s: number;
  /** Fractional motion frame shown, time_s * fps. */
  readonly frame: number;
  readonly playing: boolean;
  /** performance.now() when this frame's animate() step began. */
  readonly startedAt: number;
  /** Whether the camera follows the root (setFollowRoot; 'auto' decides per motion). */
  readonly following: boolean;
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
  /** true / false: the user's choice, kept; 'auto' (the default): on for locomotion (cameraRig.ts isLocomotion). */
  setFollowRoot(mode: boolean | 'auto'): void;
  /**
   * While held, playback stops advancing and no playback frames are drawn (camera moves and
   * changes still are), so the CPU goes to other work, e.g. inference; on release the motion
   * carries on from the same time. The page holds the viewer while the worker computes.
   */
  setHold(held: boolean): void;
  /** Calls `listener` after every rendered frame; returns the function that unsubscribes it. */
  onFrame(listener: (info: FrameInfo) => void): () => void;
  getPlayback(): playback.PlaybackState;
  getMotion(): MotionData | null;
  getSpec(): MotionSpec;
  getSkinnedMesh(): SkinnedMesh;
  /** The solved motion as bone tracks, or null before the first setMotion. */
  getAnimationClip(): AnimationClip | null;
  /**
   * Main-thread milliseconds of the last drawn frames (up to 240), oldest first: the whole
   * animate() step, i.e. playback update, bone posing (skinning input), the draw calls and the
   * onFrame listeners. The rasterisation itself runs elsewhere (GPU or GPU process) and is not in it.
   */
  frameTimes(): readonly number[];
  dispose(): void;
}

/**
 * Motion-dependent parts, replaced together by setMotion. The clip (for the exporters) and the
 * strobe (hidden by default) are built the first time they are needed, not on the way to the
 * first frame of every new motion.
 */
interface Loaded {
  readonly motion: MotionData;
  /** Solves frames as playback reaches them; the body rebuild after the first frame finishes it. */
  readonly solver: MotionSolver;
  clip: AnimationClip | null;
  strobe: Group | null;
}

export function createViewer(container: HTMLElement, motionSpec: MotionSpec): Viewer {
  const skeleton = checkMotionSpec(motionSpec);
  let frameRequested = false;
  /** Something changed since the last drawn frame. */
  let dirty = true;
  let disposed = false;
  const requestFrame = () => {
    if (disposed || frameRequested) return;
    frameRequested = true;
    requestAnimationFrame(animate);
  };
  const invalidate = () => {
    dirty = true;
    requestFrame();
  };
  const stage = createStage(container, invalidate);
  // One material each for every body and strobe: disposing them would drop their compiled shaders.
  const bodyMaterial = createBodyMaterial();
  const strobeMaterial = createStrobeMaterial();
  let humanoid = addHumanoid(stage, skeleton, standOnFloor(skeleton, restOffsets(skeleton)), bodyMaterial);
  let loaded: Loaded | null = null;
  let state = playback.initialPlayback(0);
  let strobeOn = false;
  let followMode: boolean | 'auto' = 'auto';
  let followOn = false;
  let held = false;
  /** rAF time of the last frame that advanced playback; null after a pause or hold, so time resumes without a jump. */
  let lastAdvance: number | null = null;
  const listeners = new Set<(info: FrameInfo) => void>();
  // Orbit input (and its damping) moves the camera between our frames.
  stage.controls.addEventListener('change', invalidate);

  const frameMs: number[] = [];
  function animate(timestamp: number): void {
    frameRequested = false;
    if (disposed) return;
    const start = performance.now();
    const advancing = state.playing && !held;
    if (advancing) {
      const delta_s = lastAdvance === null ? 0 : Math.min((timestamp - lastAdvance) / 1000, MAX_FRAME_DELTA_S);
      lastAdvance = timestamp;
      state = playback.advance(state, delta_s);
    } else lastAdvance = null;
    if (loaded) {
      pose(loaded, state.time_s);
      if (followOn) {
        const root = humanoid.bones[skeleton.root].position;
        followRoot(stage.camera, stage.controls.target, root.x, root.z);
      }
    }
    // True while damping still carries the camera; its 'change' event then asks for the next frame.
    const cameraMoved = stage.controls.update();
    if (!advancing && !dirty && !cameraMoved) return;
    dirty = false;
    stage.render();
    const fps = loaded ? loaded.motion.fps : motionSpec.fps;
    const info: FrameInfo = { time_s: state.time_s, duration_s: state.duration_s, frame: state.time_s * fps, playing: state.playing, startedAt: start, following: followOn };
    listeners.forEach((listener) => listener(info));
    if (frameMs.push(performance.now() - start) > FRAME_TIMES_KEPT) frameMs.shift();
    if (pendingBody && !rebuildQueued) {
      rebuildQueued = true;
      setTimeout(rebuildBody, 0);
    }
    // A motion that just ended (no loop) still needs this last frame drawn, which it was.
    if (state.playing && !held) requestFrame();
  }
  requestFrame();

  /** The motion whose body (its bind offsets) should replace the body on screen, an older one's. */
  let pendingBody: MotionSolver | null = null;
  let rebuildQueued = false;
  /** Builds the body for the motion's bone lengths (setMotion defers it past the first frame). */
  function rebuildBody(): void {
    rebuildQueued = false;
    if (disposed || !pendingBody) return;
    const offsets = bindOffsets(skeleton, pendingBody.complete());
    disposeHumanoid(humanoid, true);
    humanoid = addHumanoid(stage, skeleton, offsets, bodyMaterial);
    pendingBody = null;
    if (loaded) pose(loaded, state.time_s);
    invalidate();
  }

  /** Poses the body at a time of the motion, solving the frames up to it first. */
  function pose(target: Loaded, time_s: number): void {
    applyPose(target.solver.solveTo(frameBlend(time_s, target.motion.fps, target.motion.frames).to), time_s, humanoid.bones);
  }

  const showStrobe = (target: Loaded) => {
    if (!target.strobe) {
      target.strobe = buildStrobe(skeleton, target.motion.joints, target.motion.frames, undefined, strobeMaterial);
      stage.scene.add(target.strobe);
    }
    target.strobe.visible = true;
  };

  const alive = () => {
    if (disposed) throw new Error('viewer: used after dispose()');
  };

  return {
    setMotion(joints, frames, fps) {
      alive();
      const motion: MotionData = { joints: Float32Array.from(joints), frames, fps };
      const solver = new MotionSolver(skeleton, motion.joints, frames, fps);
      // The first frame poses the body already on screen; the body with this motion's bone
      // lengths (the median over all frames, so it solves them all) replaces it right after
      // that frame (rebuildBody), off the path to the screen.
      pendingBody = solver;
      if (loaded?.strobe) disposeStrobe(loaded.strobe, true);
      loaded = { motion, solver, clip: null, strobe: null };
      if (strobeOn) showStrobe(loaded);
      state = { ...playback.initialPlayback((frames - 1) / fps), playing: state.playing, speed: state.speed, loop: state.loop };
      pose(loaded, 0);

      const bounds = motionBounds(motion.joints);
      const centre = bounds.getCenter(new Vector3());
      // One metre of margin so shadows of limbs reaching past the joints' box stay inside.
      fitShadow(stage.sun, centre.x, centre.z, bounds.getSize(new Vector3()).length() / 2 + 1);
      const jointCount = motionSpec.parents.length;
      if (followMode === 'auto') followOn = isLocomotion(motion.joints, frames, jointCount);
      // Following: the body at its start fills the view; else the whole path does.
      frameBounds(stage.camera, stage.controls.target, followOn ? frameOfBounds(motion.joints, 0, jointCount) : bounds);
      invalidate();
    },
    play() { alive(); state = playback.play(state); invalidate(); },
    pause() { alive(); state = playback.pause(state); invalidate(); },
    setTime(time_s) { alive(); state = playback.seek(state, time_s); invalidate(); },
    setSpeed(speed) { alive(); state = playback.setSpeed(state, speed); invalidate(); },
    setLoop(loop) { alive(); state = playback.setLoop(state, loop); invalidate(); },
    setStrobe(enabled) {
      alive();
      strobeOn = enabled;
      if (loaded && enabled) showStrobe(loaded);
      else if (loaded?.strobe) loaded.strobe.visible = false;
      invalidate();
    },
    setFollowRoot(mode) {
      alive();
      followMode = mode;
      if (mode !== 'auto') followOn = mode;
      else if (loaded) followOn = isLocomotion(loaded.motion.joints, loaded.motion.frames, motionSpec.parents.length);
      invalidate();
    },
    setHold(on) {
      alive();
      held = on;
      if (!on) requestFrame();
    },
    onFrame(listener) {
      alive();
      listeners.add(listener);
      return () => listeners.delete(listener);
    },
    getPlayback: () => state,
    getMotion: () => loaded?.motion ?? null,
    getSpec: () => motionSpec,
    getSkinnedMesh: () => {
      rebuildBody();
      return humanoid.mesh;
    },
    getAnimationClip: () => {
      if (!loaded) return null;
      loaded.clip ??= buildAnimationClip(loaded.solver.complete(), boneNames(skeleton));
      return loaded.clip;
    },
    frameTimes: () => [...frameMs],
    dispose() {
      if (disposed) return;
      disposed = true;
      stage.controls.removeEventListener('change', invalidate);
      listeners.clear();
      disposeHumanoid(humanoid);
      if (loaded?.strobe) disposeStrobe(loaded.strobe);
      strobeMaterial.dispose();
      stage.dispose();
    },
  };
}

function addHumanoid(stage: Stage, skeleton: SkeletonTopology, offsets: Float64Array, material: Material): Humanoid {
  const humanoid = buildHumanoid(skeleton, offsets, material);
  stage.scene.add(humanoid.group);
  return humanoid;
}

