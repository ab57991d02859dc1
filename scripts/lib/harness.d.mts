import type { Browser } from 'playwright-core';

export declare const REPO: string;
export declare const DIST: string;
export declare const CHROMIUM_PATH: string;
export declare const PUBLIC_DIR: string;
export declare function modelsProblem(): string | null;
export declare const CHROMIUM_ARGS: readonly string[];
export declare function chromiumProblem(): string | null;
export declare function buildSite(): Promise<void>;
export declare function startPreview(): Promise<{ url: string; close: () => Promise<void> }>;
export declare function launchChromium(): Promise<Browser>;
