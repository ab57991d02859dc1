/** Reads an exported GLB's JSON and accessors directly (glTF 2.0 spec, sections 4.4 and 3.6). */
import { expect } from 'vitest';

export interface GlbNode { name?: string; translation?: number[]; rotation?: number[]; scale?: number[]; children?: number[]; mesh?: number; skin?: number }
export interface GlbJson {
  asset: { version: string };
  scene?: number;
  scenes: { nodes: number[] }[];
  nodes: GlbNode[];
  skins: { joints: number[]; inverseBindMatrices: number; skeleton?: number }[];
  animations: { channels: { sampler: number; target: { node: number; path: string } }[]; samplers: { input: number; output: number; interpolation?: string }[] }[];
  accessors: { bufferView: number; byteOffset?: number; componentType: number; count: number; type: string; min?: number[]; max?: number[] }[];
  bufferViews: { buffer: number; byteOffset?: number; byteLength: number; byteStride?: number }[];
}

const WIDTH: Record<string, number> = { SCALAR: 1, VEC2: 2, VEC3: 3, VEC4: 4, MAT4: 16 };
const FLOAT = 5126;

export interface Glb { json: GlbJson; bin: DataView }

/** Splits a GLB into its JSON and BIN chunks, checking the header. */
export function readGlb(buffer: ArrayBuffer): Glb {
  const view = new DataView(buffer);
  expect(view.getUint32(0, true)).toBe(0x46546c67); // 'glTF'
  expect(view.getUint32(4, true)).toBe(2);
  expect(view.getUint32(8, true)).toBe(buffer.byteLength);
  const jsonLength = view.getUint32(12, true);
  expect(view.getUint32(16, true)).toBe(0x4e4f534a); // 'JSON'
  const json = JSON.parse(new TextDecoder().decode(new Uint8Array(buffer, 20, jsonLength))) as GlbJson;
  const binStart = 20 + jsonLength;
  expect(view.getUint32(binStart + 4, true)).toBe(0x004e4942); // 'BIN'
  return { json, bin: new DataView(buffer, binStart + 8, view.getUint32(binStart, true)) };
}

/** A float accessor's values, (count, width) flat. */
export function floatAccessor(glb: Glb, index: number): Float64Array {
  const accessor = glb.json.accessors[index];
  expect(accessor.componentType).toBe(FLOAT);
  const view = glb.json.bufferViews[accessor.bufferView];
  const width = WIDTH[accessor.type];
  const stride = view.byteStride ?? width * 4;
  const start = (view.byteOffset ?? 0) + (accessor.byteOffset ?? 0);
  const out = new Float64Array(accessor.count * width);
  for (let i = 0; i < accessor.count; i++) {
    for (let k = 0; k < width; k++) out[i * width + k] = glb.bin.getFloat32(start + i * stride + k * 4, true);
  }
  return out;
}

/** Per joint name: its node's rest transform and per-frame animated translation and rotation. */
export function nodeTracks(glb: Glb, names: readonly string[]) {
  const animation = glb.json.animations[0];
  return names.map((name) => {
    const index = glb.json.nodes.findIndex((n) => n.name === name);
    if (index < 0) throw new Error(`GLB has no node ${name}`);
    const node = glb.json.nodes[index];
    const track = (path: string) => {
      const channel = animation.channels.find((c) => c.target.node === index && c.target.path === path);
      return channel ? floatAccessor(glb, animation.samplers[channel.sampler].output) : null;
    };
    return {
      index,
      node,
      restTranslation: node.translation ?? [0, 0, 0],
      restRotation: node.rotation ?? [0, 0, 0, 1],
      translation: track('translation'),
      rotation: track('rotation'),
    };
  });
}
