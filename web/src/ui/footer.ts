/** Licence and attribution, verbatim from the manifest (never parsed as HTML). */
import type { Manifest } from '../manifest';
import { el } from './dom';

/** The text as one sentence with exactly one closing full stop, however the manifest ends it. */
export function sentence(text: string): string {
  return `${text.trim().replace(/[.\s]+$/, '')}.`;
}

export function createFooter(manifest: Manifest): HTMLElement {
  const { licence } = manifest;
  // "CC BY-NC 4.0" and the like: say plainly what NC means for the user.
  const nonCommercial = /\bNC\b/.test(licence.models) ? ' Non-commercial use only.' : '';
  return el('footer', { attrs: { id: 'licence' } }, [
    el('p', { text: `Models (${manifest.name}): ${licence.models}.${nonCommercial} ${licence.attribution}` }),
    el('p', { text: `Training data: ${sentence(manifest.training_data)} Code: ${licence.code}.` }),
  ]);
}
