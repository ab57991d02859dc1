import type { Browser } from 'playwright-core';

export type PythonVersion = [major: number, minor: number];

/** One Python environment that `npm test` creates and keeps installed. */
export interface PythonEnvSpec {
  dir: string;
  wants: string;
  candidates: readonly string[];
  accepts: (version: PythonVersion) => boolean;
  packages: readonly string[];
  inputs: () => string[];
  changed: string;
  check: string | null;
  libraries: readonly string[];
}

export type ChromiumPlan =
  | { action: 'use'; path: string }
  | { action: 'apt' }
  | { action: 'fail'; problem: string };

export declare const REPO: string;
export declare const DIST: string;
export declare const DEFAULT_CHROMIUM: string;
export declare const CHROMIUM_PATH: string;
export declare const PUBLIC_DIR: string;
export declare const CHROMIUM_ARGS: readonly string[];
export declare const STAMP_FILE: string;
export declare const PYTHON_ENV: PythonEnvSpec;
export declare const BLENDER_ENV: PythonEnvSpec;

export declare function formatDuration(ms: number): string;
export declare function stampOf(parts: readonly string[]): string;
export declare function installNeeded(stampFile: string, stamp: string): 'first install' | 'changed' | null;
export declare function pickPython(
  candidates: readonly string[],
  accepts: (version: PythonVersion) => boolean,
  versionOf?: (command: string) => PythonVersion | null,
): { command: string; version: PythonVersion } | null;
export declare function chromiumPlan(machine: {
  found: string | null;
  override: string | undefined;
  isRoot: boolean;
  hasApt: boolean;
}): ChromiumPlan;
export declare function which(name: string, searchPath?: string): string | null;
export declare function findChromium(env?: Record<string, string | undefined>, defaultPath?: string): string | null;
export declare function pythonVersion(command: string): PythonVersion | null;
export declare function nodeModulesState(project?: string): 'missing' | 'stale' | 'ok';
export declare function setupStep(title: string, reason: string, action: () => string | null): string | null;
export declare function ensureNodeModules(): string | null;
export declare function ensureChromium(): string | null;
export declare function ensurePythonEnv(spec: PythonEnvSpec): string | null;

export declare function modelsProblem(): string | null;
export declare function chromiumProblem(): string | null;
export declare function buildSite(): Promise<void>;
export declare function startPreview(): Promise<{ url: string; close: () => Promise<void> }>;
export declare function launchChromium(): Promise<Browser>;
