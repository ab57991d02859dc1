/**
 * GLB / BVH / JSON download buttons for the motion on screen. The files are
 * written by web/src/export/; this module only names them and hands them to the browser.
 */
import { exportBVH, exportGLB, exportJointsJSON } from '../export';
import type { MotionSpec, Viewer } from '../render';
import type { GenerateParams } from '../protocol';
import { el } from './dom';

export interface ShownMotion {
  readonly joints: Float32Array;
  readonly frames: number;
  readonly fps: number;
  readonly params: GenerateParams;
  readonly unconditional: boolean;
  /** Whether the joints are the clean-up's (the JSON says so). */
  readonly cleanup: boolean;
  /** Segments joined into it; 1 for a single prompt. */
  readonly segments: number;
}

export interface Downloads {
  readonly root: HTMLElement;
  /** Enables the buttons for `motion` (what the viewer shows now). */
  setMotion(motion: ShownMotion): void;
}

/**
 * "A person walks, then sits!" at seed 7, NFE 2, ω 4, 4 s ->
 * "mlct-a-person-walks-then-sits-seed7-nfe2-w4.0-4.0s": every control in the name, so two
 * exports of the same prompt and seed with other settings do not overwrite each other.
 */
export function fileStem(motion: ShownMotion): string {
  const p = motion.params;
  const words = motion.unconditional ? 'unconditional' : p.prompt.toLowerCase().replace(/[^a-z0-9]+/g, '-').replace(/^-|-$/g, '').slice(0, 40).replace(/-$/, '');
  // A timeline's params are its first segment's, its seconds the whole's.
  if (motion.segments > 1) return `mlct-timeline${motion.segments}-${words || 'motion'}-seed${p.seed}-${p.seconds.toFixed(1)}s`;
  return `mlct-${words || 'motion'}-seed${p.seed}-nfe${p.nfe}-w${p.omega.toFixed(1)}-${p.seconds.toFixed(1)}s`;
}

function save(blob: Blob, name: string): void {
  const url = URL.createObjectURL(blob);
  const link = el('a', { attrs: { href: url, download: name } });
  document.body.append(link);
  link.click();
  link.remove();
  // Revoke after the click has been handled; revoking at once can cancel the download.
  setTimeout(() => URL.revokeObjectURL(url), 10_000);
}

export function createDownloads(viewer: Viewer, spec: MotionSpec, onError: (message: string) => void): Downloads {
  let current: ShownMotion | null = null;
  const make = (id: string, label: string, build: (m: ShownMotion) => Promise<{ blob: Blob; ext: string }>) => {
    const button = el('button', { text: label, attrs: { id, type: 'button', disabled: '' } });
    button.addEventListener('click', () => {
      const motion = current;
      if (!motion) return;
      build(motion)
        .then(({ blob, ext }) => save(blob, `${fileStem(motion)}.${ext}`))
        .catch((error: unknown) => onError(`${label} failed: ${error instanceof Error ? error.message : String(error)}`));
    });
    return button;
  };
  const buttons = [
    make('download-glb', 'Download GLB', async () => ({ blob: new Blob([await exportGLB(viewer)], { type: 'model/gltf-binary' }), ext: 'glb' })),
    // A cleaned motion keeps its bone lengths: rotations alone, which every BVH reader takes the same way.
    make('download-bvh', 'Download BVH', async (m) => ({ blob: new Blob([exportBVH(m.joints, m.frames, m.fps, spec, { rotationOnly: m.cleanup })], { type: 'text/plain' }), ext: 'bvh' })),
    make('download-json', 'Download JSON', async (m) => ({
      blob: new Blob([exportJointsJSON(m.joints, m.frames, m.fps, spec, { ...m.params, unconditional: m.unconditional, cleanup: m.cleanup, segments: m.segments })], { type: 'application/json' }),
      ext: 'json',
    })),
  ];
  return {
    root: el('div', { className: 'downloads', attrs: { id: 'downloads' } }, buttons),
    setMotion(motion) {
      current = motion;
      for (const button of buttons) button.disabled = false;
    },
  };
}
