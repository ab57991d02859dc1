/**
 * Where the tests find the exported models and the Python test vectors.
 * Both are written by the export (mlct export / python -m mlct_export.make_vectors);
 * MLCT_MODELS_DIR / MLCT_VECTORS_DIR point the tests at another export.
 */
import { existsSync, readFileSync } from 'node:fs';
import { join, resolve } from 'node:path';

const repo = resolve(import.meta.dirname, '../../..');
export const MODELS_DIR = resolve(process.env.MLCT_MODELS_DIR ?? join(repo, 'public/models'));
export const VECTORS_DIR = resolve(process.env.MLCT_VECTORS_DIR ?? join(repo, 'tests/vectors'));

export function modelsPresent(): boolean {
  return existsSync(join(MODELS_DIR, 'manifest.json'));
}

export function vectorsPresent(name: string): boolean {
  return existsSync(join(VECTORS_DIR, name));
}

/** Why a test is skipped while the export has not run yet. */
export function missingReason(path: string): string {
  return `${path} is absent: run the export (mlct export) first`;
}

export function readJson(path: string): unknown {
  return JSON.parse(readFileSync(path, 'utf8'));
}

/**
 * The list of cases in a vector file. Every file carries "meta" (CONTRACT.md), so the
 * list sits beside it; a bare array is accepted too.
 */
export function vectorCases<T>(name: string): T[] {
  const json = readJson(join(VECTORS_DIR, name));
  if (Array.isArray(json)) return json as T[];
  if (typeof json === 'object' && json !== null) {
    const lists = Object.entries(json).filter(([key, value]) => key !== 'meta' && Array.isArray(value));
    if (lists.length === 1) return (lists[0] as [string, T[]])[1];
    throw new Error(`${name}: expected one list of cases beside "meta", found ${lists.map(([k]) => k).join(', ') || 'none'}`);
  }
  throw new Error(`${name}: not a JSON object or array`);
}
