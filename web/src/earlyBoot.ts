/**
 * What boot.ts hands to main.ts (window.mlctBoot): the inference worker it started, the page
 * settings and the manifest request. Types only, in a module of their own, so that boot.ts
 * (which loads main.ts) and main.ts (which takes over its work) never import each other.
 */
import type { ClientEvents, MotionClient } from './client';
import type { Manifest } from './manifest';
import type { PageSettings } from './settings';

export interface EarlyBoot {
  readonly client: MotionClient;
  readonly settings: PageSettings;
  readonly wasmPaths: string | undefined;
  /** The validated manifest; "init" was sent with it already. */
  readonly manifest: Promise<Manifest>;
  /** The worker's events so far are replayed to `events`, and later ones go straight to it. */
  attach(events: ClientEvents): void;
}

declare global {
  interface Window {
    mlctBoot?: EarlyBoot | { readonly error: unknown };
  }
}
