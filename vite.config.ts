/**
 * Builds web/ into web/dist/ with public/ (models + manifest) copied beside it.
 *
 * onnxruntime-web pitfall (docs/TOOLCHAIN.md): if Vite bundles ORT's threaded
 * .mjs glue into the app, multi-threaded sessions hang. So the production
 * build imports ORT's "extern wasm" builds and ships the glue + .wasm files
 * untouched under ort/ (the worker points env.wasm.wasmPaths there), and the
 * dev server serves ORT unbundled (optimizeDeps.exclude).
 */
import { copyFileSync, existsSync, mkdirSync, readFileSync, writeFileSync } from 'node:fs';
import { dirname, join, resolve } from 'node:path';
import { fileURLToPath } from 'node:url';
import { defineConfig, type Plugin } from 'vite';

const root = dirname(fileURLToPath(import.meta.url));
const ortDist = join(root, 'node_modules/onnxruntime-web/dist');

/** Headers that make the page cross-origin isolated, which WASM threads need (SharedArrayBuffer). */
export const ISOLATION_HEADERS = {
  'Cross-Origin-Opener-Policy': 'same-origin',
  'Cross-Origin-Embedder-Policy': 'require-corp',
} as const;

/** The glue + binaries the two ORT builds load at run time (wasm: plain; webgpu: asyncify). */
const ORT_RUNTIME_FILES = [
  'ort-wasm-simd-threaded.mjs',
  'ort-wasm-simd-threaded.wasm',
  'ort-wasm-simd-threaded.asyncify.mjs',
  'ort-wasm-simd-threaded.asyncify.wasm',
];

/** The ORT build every browser can fall back to: kept by the service worker at install. */
const ORT_PLAIN_FILES = ORT_RUNTIME_FILES.filter((file) => !file.includes('.asyncify.'));

/**
 * Fills the service worker's file list (web/src/sw.ts, PRECACHE) with this build's output:
 * the page, its hashed scripts and styles, ORT's plain build and the manifest and tokenizer
 * files (not the .onnx models, which the inference worker keeps itself). bench.html stays out.
 */
function precacheList(): Plugin {
  return {
    name: 'mlct-precache-list',
    apply: 'build',
    generateBundle(_options, bundle) {
      const sw = bundle['sw.js'];
      if (!sw || sw.type !== 'chunk') return;
      const own = Object.keys(bundle).filter((name) => name !== 'sw.js' && !name.endsWith('.map') && !/(^|\/)bench[.-]/.test(name));
      const list = ['./', ...own, ...ORT_PLAIN_FILES.map((file) => `ort/${file}`), ...modelJsonFiles()];
      const code = sw.code.replace(/([`'"])__MLCT_PRECACHE__\1/, JSON.stringify(JSON.stringify(list)));
      if (code === sw.code) throw new Error('sw.js: the __MLCT_PRECACHE__ placeholder was not found');
      sw.code = code;
    },
  };
}

/** models/manifest.json and the tokenizer files it names, when the export is there. */
function modelJsonFiles(): string[] {
  const manifestPath = join(PUBLIC_DIR, 'models/manifest.json');
  if (!existsSync(manifestPath)) return [];
  const text = (JSON.parse(readFileSync(manifestPath, 'utf8')) as { text?: { tokenizer?: string; tokenizer_config?: string } }).text ?? {};
  return ['models/manifest.json', ...[text.tokenizer, text.tokenizer_config].filter((f): f is string => typeof f === 'string').map((f) => `models/${f}`)];
}

/** Copies ORT's runtime files to dist/ort/ and writes a _headers file for static hosts that read one. */
function shipOrtRuntime(): Plugin {
  let outDir = '';
  return {
    name: 'mlct-ship-ort-runtime',
    apply: 'build',
    configResolved(config) {
      outDir = resolve(config.root, config.build.outDir);
    },
    closeBundle() {
      mkdirSync(join(outDir, 'ort'), { recursive: true });
      for (const file of ORT_RUNTIME_FILES) copyFileSync(join(ortDist, file), join(outDir, 'ort', file));
      // Netlify / Cloudflare Pages format; other hosts: see web/README.md.
      const headers = Object.entries(ISOLATION_HEADERS).map(([k, v]) => `  ${k}: ${v}`).join('\n');
      writeFileSync(join(outDir, '_headers'), `/*\n${headers}\n`);
    },
  };
}

/**
 * `vite preview` gzips every response on the fly, the .wasm included, and the .onnx files
 * too (sirv sends them without a Content-Type, which the compressor reads as text). The
 * weights barely compress (int8 23.0 -> 17.6 MB) and the cost is CPU on both ends: about 2 s
 * of server gzip per cold load plus the browser's inflate, measured on a 2-core machine
 * (uncompressed: 0.09 s for all files). So the local server sends these two kinds as they
 * are; a real static host compresses or precompresses the .wasm itself (web/README.md).
 */
function servePlainBinaries(): Plugin {
  return {
    name: 'mlct-serve-plain-binaries',
    configurePreviewServer(server) {
      // Registered here (not in a returned hook) so it runs before the compression middleware.
      server.middlewares.use((req, _res, next) => {
        if (/\.(onnx|wasm)(\?|$)/.test(req.url ?? '')) delete req.headers['accept-encoding'];
        next();
      });
    },
  };
}

const port = Number(process.env.PORT ?? 4173);
/** Folder copied into the site; its models/ holds manifest.json and the ONNX files. MLCT_PUBLIC_DIR serves another export. */
export const PUBLIC_DIR = resolve(process.env.MLCT_PUBLIC_DIR ?? join(root, 'public'));

export default defineConfig(({ command }) => ({
  root: join(root, 'web'),
  // Relative asset URLs, so the site works from any sub-path of a static host.
  base: './',
  publicDir: PUBLIC_DIR,
  build: {
    outDir: 'dist',
    emptyOutDir: true,
    target: 'es2022',
    chunkSizeWarningLimit: 1024,
    // bench.html: the worker without the scene, for `npm run bench:web`.
    // sw: the service worker, at the site root under a fixed name (its scope is the folder it is in).
    rolldownOptions: {
      input: { index: join(root, 'web/index.html'), bench: join(root, 'web/bench.html'), sw: join(root, 'web/src/sw.ts') },
      output: { entryFileNames: (chunk) => (chunk.name === 'sw' ? 'sw.js' : 'assets/[name]-[hash].js') },
    },
  },
  worker: { format: 'es' },
  server: { port, strictPort: true, headers: ISOLATION_HEADERS },
  preview: { port, strictPort: true, headers: ISOLATION_HEADERS },
  optimizeDeps: { exclude: ['onnxruntime-web'] },
  resolve: {
    alias:
      command === 'build'
        ? [
            { find: /^onnxruntime-web\/wasm$/, replacement: join(ortDist, 'ort.wasm.min.mjs') },
            { find: /^onnxruntime-web\/webgpu$/, replacement: join(ortDist, 'ort.webgpu.min.mjs') },
          ]
        : [],
  },
  // Where main.ts points env.wasm.wasmPaths: the folder shipOrtRuntime fills, only in builds.
  // __MLCT_SERVICE_WORKER__: builds ship sw.js (web/src/offline.ts registers it).
  define: { __MLCT_ORT_DIR__: JSON.stringify(command === 'build' ? 'ort/' : ''), __MLCT_SERVICE_WORKER__: JSON.stringify(command === 'build') },
  plugins: [shipOrtRuntime(), servePlainBinaries(), precacheList()],
}));
