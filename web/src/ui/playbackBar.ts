/**
 * Play/pause, scrub, speed, loop, strobe and follow-camera controls for the
 * viewer. The viewer owns playback state; this bar only forwards input and
 * mirrors the viewer's onFrame reports.
 */
import type { Viewer } from '../render';
import { el } from './dom';

const SPEEDS = [0.25, 0.5, 1, 1.5, 2] as const;

function toggle(id: string, label: string, checked: boolean, onChange: (on: boolean) => void): { label: HTMLElement; input: HTMLInputElement } {
  const input = el('input', { attrs: { id, type: 'checkbox' } });
  input.checked = checked;
  input.addEventListener('change', () => onChange(input.checked));
  return { label: el('label', { className: 'toggle' }, [input, document.createTextNode(` ${label}`)]), input };
}

export function createPlaybackBar(viewer: Viewer, fps: number): HTMLElement {
  const playButton = el('button', { text: 'Pause', attrs: { id: 'play', type: 'button' } });
  // One arrow key: one motion frame (step); the value shown is seconds.
  const scrub = el('input', { attrs: { id: 'scrub', type: 'range', min: '0', max: '1', step: String(1 / fps), value: '0', 'aria-label': 'Time' } });
  const clock = el('output', { attrs: { id: 'clock', for: 'scrub' }, text: '0.00 s' });
  const speed = el('select', { attrs: { id: 'speed', 'aria-label': 'Playback speed' } },
    SPEEDS.map((s) => {
      const option = el('option', { text: `${s}×`, attrs: { value: String(s) } });
      option.selected = s === 1;
      return option;
    }));
  let scrubbing = false;
  let playing = true;
  // Until the user sets it, Follow is the viewer's own choice per motion (on for runs and dashes).
  const follow = toggle('follow', 'Follow', false, (on) => viewer.setFollowRoot(on));

  playButton.addEventListener('click', () => (playing ? viewer.pause() : viewer.play()));
  scrub.addEventListener('pointerdown', () => (scrubbing = true));
  scrub.addEventListener('pointerup', () => (scrubbing = false));
  scrub.addEventListener('input', () => viewer.setTime(Number(scrub.value)));
  speed.addEventListener('change', () => viewer.setSpeed(Number(speed.value)));

  viewer.onFrame((info) => {
    if (info.playing !== playing) {
      playing = info.playing;
      playButton.textContent = playing ? 'Pause' : 'Play';
    }
    scrub.max = String(Math.max(info.duration_s, 0.001));
    if (!scrubbing) scrub.value = String(info.time_s);
    clock.textContent = `${info.time_s.toFixed(2)} s`;
    follow.input.checked = info.following;
  });

  return el('div', { className: 'playback', attrs: { role: 'group', 'aria-label': 'Playback' } }, [
    playButton,
    scrub,
    clock,
    speed,
    toggle('loop', 'Loop', true, (on) => viewer.setLoop(on)).label,
    toggle('strobe', 'Strobe', false, (on) => viewer.setStrobe(on)).label,
    follow.label,
  ]);
}
