/**
 * Unit tests (tests/web/) in Node. The browser end-to-end test has its own
 * config (tests/e2e/vitest.config.ts) because it needs a build and Chromium.
 */
import { defineConfig } from 'vitest/config';

export default defineConfig({
  test: {
    include: ['tests/web/**/*.test.ts'],
    environment: 'node',
    // The ONNX pipeline test loads real models; give slow shared CPUs room.
    testTimeout: 120_000,
    hookTimeout: 120_000,
    // Two cores shared with training: one test file at a time.
    fileParallelism: false,
  },
});
