"""Why more sampler steps do not help the shipped model: measurements behind docs/NFE.md.

`python -m mlct.eval.nfe_probe` writes bench/nfe_probe.{json,md}:

1. the schedule at each NFE's denoiser calls (mlct.models.sampler.step_indices on the N = 25 grid):
   grid index, t, alpha_t, sigma_t and the skip scalings c_skip, c_out;
2. how much re-injected noise the shipped denoiser removes at each of those times: for test captions,
   z0 = the NFE 1 sample, x_t = alpha_t z0 + sigma_t n, and kept(t) = <S(x_t, t) - z0, sigma_t n> /
   |sigma_t n|^2 (0: the injected noise is removed, 1: it passes through), beside c_skip(t), the
   share a skip connection alone would keep; and moved(t) = |S(x_t, t) - z0| / |z0|, how far one
   re-noise and denoise moves a sample;
3. the final latents at NFE 1, 2, 4, 8 and omega 0 and 4: RMS, the share of entries at the clamp
   (|z| = 1), the RMS distance from the NFE 1 latent of the same seed (one noise stream: noise[0] is
   shared), and FID / R@3 / MM-Dist of the decoded motions against the real test motions (one draw of
   captions and crops, mlct.eval.protocol's first replication).
5. (with --label-matched) the FID of real training motions against the real test motions when each
   test motion is stood in for by a random training motion of its own label: how far two real
   samples of the same labels lie apart for this evaluator (5 draws).
4. (with --second-steps) NFE 2 with its second call at other grid indices than the sampler's 12,
   at omega 4: where the one re-noising should go.
"""

from __future__ import annotations

import argparse
import os
import time
from pathlib import Path

import numpy as np

from mlct import SHIPPED_MODELS_DIR
from mlct.eval.settings import BENCH_OMEGA

NFE_VALUES = (1, 2, 4, 8)
OMEGAS = (0.0, BENCH_OMEGA)
DEFAULT_OUT = Path("bench/nfe_probe")


def schedule_rows(schedule) -> list[dict]:
    from mlct.models import sampler as S

    rows = []
    for nfe in NFE_VALUES:
        for k, idx in enumerate(S.step_indices(schedule, nfe)[:-1]):
            t = schedule.grid[idx]
            rows.append(
                {
                    "nfe": nfe,
                    "step": k + 1,
                    "index": idx,
                    "t": t,
                    "alpha": float(S.alpha(schedule, t)),
                    "sigma": float(S.sigma(schedule, t)),
                    "c_skip": float(S.c_skip(schedule, t)),
                    "c_out": float(S.c_out(schedule, t)),
                }
            )
    return rows


def run_probe(
    data: Path, evaluator_dir: Path, models: Path, out: Path, limit: int | None, threads: int
) -> list[Path]:
    import torch

    from mlct.data.corpus import load_split
    from mlct.data.features import canonicalize, joints_to_features
    from mlct.eval import metrics
    from mlct.eval.evaluator import load_evaluator, motion_view
    from mlct.eval.hard_bench import OnnxFeatures
    from mlct.eval.report import provenance, write_json
    from mlct.eval.train import random_crop
    from mlct.models import sampler as S

    torch.set_num_threads(threads)
    meta = provenance()
    started = time.perf_counter()
    test = load_split(data, "test")[:limit]
    evaluator = load_evaluator(evaluator_dir)
    rng = np.random.default_rng([0, 0])  # mlct.eval.protocol's first replication
    seeds = np.random.default_rng([0, 0, 1])
    captions = [rec.captions[rng.integers(len(rec.captions))] for rec in test]
    reference = evaluator.embed_motions([random_crop(rec.features, rng) for rec in test])
    motion_seeds = [int(seeds.integers(2**32)) for _ in test]
    caption_text = evaluator.embed_texts(captions)
    lengths = [len(motion_view(rec.features)) for rec in test]

    schedule = None
    kept_rows, latent_rows = [], []
    for omega in OMEGAS:
        gen = OnnxFeatures(models, 1, omega, False, threads)
        pipe = gen.pipeline
        schedule = pipe.schedule
        # 2. noise kept at each call time, from NFE 1 samples
        probe = range(min(64, len(test)))
        times = sorted({row["index"] for row in schedule_rows(schedule)} | {1})
        acc = {i: [] for i in times}
        moved = {i: [] for i in times}
        for m in probe:
            emb = gen.condition(captions[m])
            (ref,) = pipe._run("cluster", embedding=emb)
            trace, _ = pipe._sample(emb, ref, omega, motion_seeds[m], 1)
            z0 = trace.latent.astype(np.float64)
            n = np.random.default_rng([m, 5]).standard_normal(z0.shape)
            for i in times:
                t = schedule.grid[i]
                x = S.alpha(schedule, t) * z0 + S.sigma(schedule, t) * n
                (out_,) = pipe._run(
                    "denoiser",
                    sample=x[None].astype(np.float32),
                    timestep=np.asarray([t], np.float32),
                    embedding=emb,
                    omega=np.asarray([omega], np.float32),
                    reference=ref,
                )
                f = np.clip(out_[0].astype(np.float64), -1, 1)
                injected = S.sigma(schedule, t) * n
                acc[i].append(float(((f - z0) * injected).sum() / (injected * injected).sum()))
                moved[i].append(float(np.linalg.norm(f - z0) / np.linalg.norm(z0)))
        for i in times:
            t = schedule.grid[i]
            kept_rows.append(
                {
                    "omega": omega,
                    "index": i,
                    "t": t,
                    "sigma": float(S.sigma(schedule, t)),
                    "c_skip": float(S.c_skip(schedule, t)),
                    "kept": float(np.mean(acc[i])),
                    "moved": float(np.mean(moved[i])),
                    "samples": len(acc[i]),
                }
            )
        # 3. final latents and decoded quality per NFE
        first: list[np.ndarray] = []
        for nfe in NFE_VALUES:
            g = OnnxFeatures(models, nfe, omega, False, threads)
            latents, motions = [], []
            for m in range(len(test)):
                emb = g.condition(captions[m])
                (ref,) = g.pipeline._run("cluster", embedding=emb)
                trace, _ = g.pipeline._sample(emb, ref, omega, motion_seeds[m], nfe)
                z = trace.latent.astype(np.float32)
                latents.append(z)
                frames = min(max(lengths[m] + 1, g.pipeline.frame_range[0]), g.pipeline.frame_range[1])
                joints, _ = g.pipeline._decode(z, frames)
                motions.append(joints_to_features(canonicalize(joints)))
            z = np.stack(latents).astype(np.float64)
            if nfe == 1:
                first = latents
            drift = np.sqrt(np.mean((z - np.stack(first)) ** 2))
            motion = evaluator.embed_motions(motions)
            top = metrics.r_precision(caption_text, motion, np.random.default_rng([0, 0, 9]))
            latent_rows.append(
                {
                    "omega": omega,
                    "nfe": nfe,
                    "latent_rms": float(np.sqrt(np.mean(z**2))),
                    "clamped_share": float(np.mean(np.abs(z) >= 1.0 - 1e-6)),
                    "rms_from_nfe1": float(drift),
                    "fid": metrics.fid(reference, motion),
                    "r_precision_top3": float(top[2]),
                    "mm_dist": metrics.mm_dist(caption_text, motion),
                }
            )
            print(latent_rows[-1])
    payload = {
        "meta": meta
        | {
            "models": str(models),
            "test_motions": len(test),
            "threads": threads,
            "seconds": round(time.perf_counter() - started, 1),
            "load_average_1m_end": os.getloadavg()[0],
        },
        "schedule": schedule_rows(schedule),
        "noise_kept": kept_rows,
        "latents": latent_rows,
    }
    out.parent.mkdir(parents=True, exist_ok=True)
    json_path = out.with_suffix(".json")
    write_json(json_path, payload)
    md_path = out.with_suffix(".md")
    md_path.write_text(probe_markdown(payload), encoding="utf-8")
    return [json_path, md_path]


def sample_at(schedule, denoise, draws: np.ndarray, indices: list[int]) -> np.ndarray:
    """Algorithm 2 (mlct.models.sampler.sample) at the given grid indices instead of step_indices'."""
    from mlct.models import sampler as S

    x = draws[0].astype(np.float64)
    z0 = x
    for k, idx in enumerate(indices):
        t = schedule.grid[idx]
        if k > 0:
            x = S.alpha(schedule, t) * z0 + S.sigma(schedule, t) * draws[k]
        z0 = np.clip(np.asarray(denoise(x.astype(np.float32), t), dtype=np.float64), -1.0, 1.0)
    return z0


def second_step_rows(
    data: Path, evaluator_dir: Path, models: Path, limit: int | None, threads: int, seconds: list[int]
) -> list[dict]:
    """FID / old R@3 / MM-Dist of NFE 2 with its second call at each grid index in `seconds`."""
    import torch

    from mlct.data.corpus import load_split
    from mlct.data.features import canonicalize, joints_to_features
    from mlct.eval import metrics
    from mlct.eval.evaluator import load_evaluator, motion_view
    from mlct.eval.hard_bench import OnnxFeatures
    from mlct.eval.train import random_crop
    from mlct.inference import noise

    torch.set_num_threads(threads)
    test = load_split(data, "test")[:limit]
    evaluator = load_evaluator(evaluator_dir)
    rng = np.random.default_rng([0, 0])
    seeds = np.random.default_rng([0, 0, 1])
    captions = [rec.captions[rng.integers(len(rec.captions))] for rec in test]
    reference = evaluator.embed_motions([random_crop(rec.features, rng) for rec in test])
    motion_seeds = [int(seeds.integers(2**32)) for _ in test]
    caption_text = evaluator.embed_texts(captions)
    g = OnnxFeatures(models, 2, BENCH_OMEGA, False, threads)
    pipe = g.pipeline
    omega_in = np.asarray([BENCH_OMEGA], np.float32)
    rows = []
    for second in seconds:
        motions = []
        for m, rec in enumerate(test):
            emb = g.condition(captions[m])
            (ref,) = pipe._run("cluster", embedding=emb)

            def denoise(x: np.ndarray, t: float, emb=emb, ref=ref) -> np.ndarray:
                (out,) = pipe._run(
                    "denoiser", sample=x[None], timestep=np.asarray([t], np.float32), embedding=emb,
                    omega=omega_in, reference=ref,
                )
                return out[0]

            draws = noise.generation_noise(motion_seeds[m], 2, pipe.latent_shape)
            z = sample_at(pipe.schedule, denoise, draws, [pipe.schedule.N - 1, second]).astype(np.float32)
            frames = min(max(len(motion_view(rec.features)) + 1, pipe.frame_range[0]), pipe.frame_range[1])
            joints, _ = pipe._decode(z, frames)
            motions.append(joints_to_features(canonicalize(joints)))
        motion = evaluator.embed_motions(motions)
        top = metrics.r_precision(caption_text, motion, np.random.default_rng([0, 0, 9]))
        rows.append(
            {
                "second_index": second,
                "t": pipe.schedule.grid[second],
                "fid": metrics.fid(reference, motion),
                "r_precision_top3": float(top[2]),
                "mm_dist": metrics.mm_dist(caption_text, motion),
            }
        )
        print(rows[-1])
    return rows


def label_matched_fid(data: Path, evaluator_dir: Path, draws: int = 5) -> dict:
    """FID of label-matched real training motions against the test crops of replication r."""
    from mlct.data.corpus import load_split, read_labels
    from mlct.eval import metrics
    from mlct.eval.evaluator import load_evaluator
    from mlct.eval.train import random_crop

    test, train = load_split(data, "test"), load_split(data, "train")
    actions, styles = read_labels(data, "action"), read_labels(data, "style")
    by_label: dict[tuple, list[int]] = {}
    for i, rec in enumerate(train):
        by_label.setdefault((actions[rec.name], styles[rec.name]), []).append(i)
    keep = [i for i, rec in enumerate(test) if (actions[rec.name], styles[rec.name]) in by_label]
    evaluator = load_evaluator(evaluator_dir)
    values = []
    for r in range(draws):
        rng = np.random.default_rng([0, r])
        reference = evaluator.embed_motions([random_crop(test[i].features, rng) for i in keep])
        stand_ins = []
        for i in keep:
            pool = by_label[(actions[test[i].name], styles[test[i].name])]
            stand_ins.append(random_crop(train[pool[rng.integers(len(pool))]].features, rng))
        values.append(metrics.fid(reference, evaluator.embed_motions(stand_ins)))
    return {"test_motions": len(keep), **vars(metrics.mean_interval(values))}


def probe_markdown(payload: dict) -> str:
    from mlct.eval.report import commit_text, markdown_table

    meta = payload["meta"]
    sched = markdown_table(
        ["NFE", "call", "grid index", "t", "alpha", "sigma", "c_skip", "c_out"],
        [
            [str(r["nfe"]), str(r["step"]), str(r["index"]), f"{r['t']:.4f}", f"{r['alpha']:.4f}",
             f"{r['sigma']:.4f}", f"{r['c_skip']:.4f}", f"{r['c_out']:.4f}"]
            for r in payload["schedule"]
        ],
    )
    kept = markdown_table(
        ["omega", "grid index", "t", "sigma", "c_skip", "noise kept", "moved |S - z0| / |z0|"],
        [
            [f"{r['omega']:g}", str(r["index"]), f"{r['t']:.4f}", f"{r['sigma']:.4f}", f"{r['c_skip']:.4f}",
             f"{r['kept']:.3f}", f"{r['moved']:.3f}"]
            for r in payload["noise_kept"]
        ],
    )
    lat = markdown_table(
        ["omega", "NFE", "latent RMS", "share at the clamp", "RMS from NFE 1", "FID", "old R@3", "MM-Dist"],
        [
            [f"{r['omega']:g}", str(r["nfe"]), f"{r['latent_rms']:.3f}", f"{r['clamped_share']:.3f}",
             f"{r['rms_from_nfe1']:.3f}", f"{r['fid']:.5f}", f"{r['r_precision_top3']:.3f}",
             f"{r['mm_dist']:.3f}"]
            for r in payload["latents"]
        ],
    )
    second = payload.get("second_step")
    second_lines = []
    if second:
        second_lines = [
            "## NFE 2 with its second call elsewhere (omega 4; the sampler uses grid index 12)",
            "",
            markdown_table(
                ["second call: grid index", "t", "FID", "old R@3", "MM-Dist"],
                [
                    [str(r["second_index"]), f"{r['t']:.4f}", f"{r['fid']:.5f}",
                     f"{r['r_precision_top3']:.3f}", f"{r['mm_dist']:.3f}"]
                    for r in second
                ],
            ),
            "",
        ]
    matched = payload.get("label_matched_fid")
    if matched:
        second_lines += [
            "## Two real samples of the same labels",
            "",
            f"FID of real training motions standing in for the {matched['test_motions']} test motions whose "
            f"label has training motions (one random training motion of the same action and style each): "
            f"{matched['mean']:.5f} ± {matched['ci95']:.5f} over {matched['repeats']} draws.",
            "",
        ]
    return "\n".join(
        [
            "# NFE probe of the shipped model",
            "",
            f"Models `{meta['models']}`; {meta['test_motions']} test motions, one draw of captions, crops "
            "and seeds (mlct.eval.protocol's first replication). docs/NFE.md reads these tables.",
            "",
            "## The denoiser's call times (N = 25 grid, step indices round(linspace(24, 0, NFE + 1)))",
            "",
            sched,
            "",
            "## Re-injected noise the denoiser removes",
            "",
            "z0: the NFE 1 sample of a test caption (first 64); x_t = alpha_t z0 + sigma_t n with fresh n; "
            "noise kept = <S(x_t, t) - z0, sigma_t n> / |sigma_t n|^2 (0: removed, 1: passed through).",
            "",
            kept,
            "",
            "## Final latents and decoded quality (one replication, no interval)",
            "",
            lat,
            "",
            *second_lines,
            f"Written by `python -m mlct.eval.nfe_probe` at commit {commit_text(meta)}, {meta['created']}, "
            "in "
            f"{meta['seconds']:.0f} s on {meta['threads']} thread(s), 1-minute load average "
            f"{meta['load_average_1m']:.2f} at the start, {meta['load_average_1m_end']:.2f} at the end"
            + (
                "; the sections after the final latents were added to it by "
                "`--second-steps 3 6 9 12 15 18 21` and `--label-matched` "
                "(each rewrites this file from OUT.json)."
                if second or matched
                else "."
            ),
            "",
        ]
    )


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m mlct.eval.nfe_probe", description=__doc__.splitlines()[0])
    p.add_argument("--data", type=Path, default=Path("data/bandai-hml"))
    p.add_argument("--evaluator", type=Path, default=Path("runs/evaluator"))
    p.add_argument("--models", type=Path, default=SHIPPED_MODELS_DIR)
    p.add_argument("--out", type=Path, default=DEFAULT_OUT)
    p.add_argument("--limit", type=int, default=None, help="the first N test motions")
    p.add_argument("--threads", type=int, default=1)
    p.add_argument(
        "--second-steps", type=int, nargs="*", default=None,
        help="only add the NFE 2 sweep of the second call's grid index to an existing OUT.json",
    )
    p.add_argument("--label-matched", action="store_true", help="only add the label-matched real FID")
    args = p.parse_args(argv)
    if args.label_matched:
        import json

        from mlct.eval.report import write_json

        json_path = args.out.with_suffix(".json")
        payload = json.loads(json_path.read_text(encoding="utf-8"))
        payload["label_matched_fid"] = label_matched_fid(args.data, args.evaluator)
        write_json(json_path, payload)
        args.out.with_suffix(".md").write_text(probe_markdown(payload), encoding="utf-8")
        print(payload["label_matched_fid"])
        return 0
    if args.second_steps is not None:
        import json

        from mlct.eval.report import write_json

        json_path = args.out.with_suffix(".json")
        payload = json.loads(json_path.read_text(encoding="utf-8"))
        payload["second_step"] = second_step_rows(
            args.data, args.evaluator, args.models, args.limit, args.threads, args.second_steps
        )
        write_json(json_path, payload)
        args.out.with_suffix(".md").write_text(probe_markdown(payload), encoding="utf-8")
        print(f"wrote {json_path} and {args.out.with_suffix('.md')}")
        return 0
    for path in run_probe(args.data, args.evaluator, args.models, args.out, args.limit, args.threads):
        print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
