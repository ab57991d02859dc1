/**
 * Two ways to read the exported BVH back in tests: three.js's BVHLoader with the correction
 * docs/EXPORTS.md gives its users, and a plain parse of the numbers for exact comparisons.
 */
import type { AnimationClip, Skeleton } from 'three';
import { BVHLoader } from 'three/examples/jsm/loaders/BVHLoader.js';

/**
 * BVHLoader output with position channels taken as the joint's whole translation: the loader
 * adds each joint's OFFSET to them, where BVH (Biovision, Blender) replaces the OFFSET.
 */
export function loadBVH(text: string): { skeleton: Skeleton; clip: AnimationClip } {
  const { skeleton, clip } = new BVHLoader().parse(text);
  for (const track of clip.tracks) {
    if (!track.name.endsWith('.position')) continue;
    const bone = skeleton.getBoneByName(track.name.slice(0, -'.position'.length));
    if (!bone) throw new Error(`BVH track ${track.name} has no bone`);
    for (let i = 0; i < track.values.length; i += 3) {
      track.values[i] -= bone.position.x;
      track.values[i + 1] -= bone.position.y;
      track.values[i + 2] -= bone.position.z;
    }
  }
  return { skeleton, clip };
}

export interface BvhNumbers {
  /** Joint names in file order (depth first). */
  readonly names: string[];
  readonly offsets: Map<string, number[]>;
  readonly channels: Map<string, string[]>;
  /** End Site offset of each leaf joint. */
  readonly endSites: Map<string, number[]>;
  readonly frames: number;
  readonly frameTime: number;
  /** One row of channel values per frame, in file order. */
  readonly motion: number[][];
}

/** The hierarchy and motion numbers of a BVH file, without interpreting them. */
export function parseBVHNumbers(text: string): BvhNumbers {
  const lines = text.split('\n').map((l) => l.trim()).filter((l) => l.length > 0);
  const names: string[] = [];
  const offsets = new Map<string, number[]>();
  const channels = new Map<string, string[]>();
  const endSites = new Map<string, number[]>();
  let inEndSite = false;
  let i = 1;
  for (; lines[i] !== 'MOTION'; i++) {
    const [head, ...rest] = lines[i].split(/\s+/);
    if (head === 'ROOT' || head === 'JOINT') names.push(rest[0]);
    else if (head === 'End') inEndSite = true;
    else if (head === 'OFFSET') {
      const values = rest.map(Number);
      if (inEndSite) endSites.set(names[names.length - 1], values);
      else offsets.set(names[names.length - 1], values);
    } else if (head === 'CHANNELS') channels.set(names[names.length - 1], rest.slice(1));
    else if (head === '}' && inEndSite) inEndSite = false;
  }
  const frames = Number(lines[i + 1].replace('Frames:', ''));
  const frameTime = Number(lines[i + 2].replace('Frame Time:', ''));
  const motion = lines.slice(i + 3).map((row) => row.split(/\s+/).map(Number));
  return { names, offsets, channels, endSites, frames, frameTime, motion };
}
