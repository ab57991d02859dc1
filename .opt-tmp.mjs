import * as ort from 'onnxruntime-web/wasm';
import { readFileSync } from 'node:fs';
ort.env.wasm.numThreads = 1;
const m = JSON.parse(readFileSync('public/models/manifest.json', 'utf8'));
const files = Object.fromEntries(Object.entries(m.models).map(([k, v]) => [k, readFileSync('public/models/' + v.file)]));
const n = m.latent.tokens, d = m.latent.dim;
const levels = process.argv.slice(2);
for (const level of levels) {
  const row = [level];
  for (const [k, bytes] of Object.entries(files)) {
    if (k === 'cluster') continue;
    const t = performance.now();
    const s = await ort.InferenceSession.create(bytes, { graphOptimizationLevel: level });
    const create = performance.now() - t;
    let feeds;
    if (k === 'denoiser') feeds = { sample: new ort.Tensor('float32', new Float32Array(n*d), [1,n,d]), timestep: new ort.Tensor('float32', Float32Array.of(0.5), [1]), embedding: new ort.Tensor('float32', new Float32Array(384).fill(0.05), [1,384]), omega: new ort.Tensor('float32', Float32Array.of(4), [1]), reference: new ort.Tensor('float32', new Float32Array(n*d), [1,n,d]) };
    else if (k === 'decoder') feeds = { latent: new ort.Tensor('float32', new Float32Array(n*d), [1,n,d]), length: new ort.Tensor('int64', BigInt64Array.of(80n), [1]) };
    else feeds = { input_ids: new ort.Tensor('int64', BigInt64Array.from([101n, 1037n, 2711n, 7365n, 2830n, 102n]), [1,6]), attention_mask: new ort.Tensor('int64', BigInt64Array.from([1n,1n,1n,1n,1n,1n]), [1,6]) };
    for (let i = 0; i < 20; i++) await s.run(feeds);
    const times = [];
    for (let i = 0; i < 30; i++) { const a = performance.now(); await s.run(feeds); times.push(performance.now() - a); }
    times.sort((a, b) => a - b);
    row.push(`${k}: create ${create.toFixed(0)} run ${times[15].toFixed(2)}`);
    await s.release();
  }
  console.log(row.join(' | '));
}
