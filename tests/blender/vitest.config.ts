/**
 * Real-client test: exported BVH and GLB files imported by Blender (bpy 5.0, Blender as a Python
 * module). Needs MLCT_BLENDER_PYTHON, the Python of a venv with bpy (.venv-blender/bin/python).
 */
import { defineConfig } from 'vitest/config';

export default defineConfig({
  test: {
    root: '.',
    include: ['tests/blender/**/*.test.ts'],
    environment: 'node',
    testTimeout: 180_000,
    hookTimeout: 180_000,
    fileParallelism: false,
  },
});
