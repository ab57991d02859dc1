"""The rows of bench/quality: which run directory, NFE and omega each one measures.

Run directories are looked up under the bench's runs folder by these names; a row whose directory
is absent is reported as "not trained", never filled in. Defaults follow the paper where it
speaks: omega 4 (its Table 7) and NFE 2 for the rows that compare components (the product's
default NFE); the omega sweep varies omega at inference on the main run, which is meaningful only
because our denoiser takes omega as an input (docs/CONTRACT.md).
"""

from __future__ import annotations

from dataclasses import dataclass

from mlct import SHIPPED_RUN
from mlct.eval.settings import BENCH_NFE, BENCH_OMEGA

MAIN_RUN = SHIPPED_RUN  # the ONNX export in public/models is made from it
# The history rows are the shipped versions of docs/HISTORY.md. The ablation runs train on a shorter
# budget (configs/ablations/: 1,500 steps), so they compare with ct_cpu_short, the full method on it.
SHORT_RUN = "ct_cpu_short"
DEFAULT_OMEGA = BENCH_OMEGA
DEFAULT_NFE = BENCH_NFE
NFE_VALUES = (1, 2, 4, 8)
OMEGA_VALUES = (0.0, 1.0, 2.0, 4.0, 6.0, 8.0)  # within ct_cpu's trained range [0, 8]
# The paper uses K = 2048 clusters for ~45k HumanML3D texts (~4.5%); ct_cpu uses K = 128 for our
# ~15k captions. The sweep brackets it on the short budget (K = 128 is ct_cpu_short itself).
K_VALUES = (32, 128, 512)


@dataclass(frozen=True)
class BenchRow:
    key: str  # stable id in quality.json
    label: str
    group: str  # real | mlct | history | baseline | ablation | omega | clusters
    run: str | None  # run directory name under the runs folder; None for the Real row
    nfe: int | None = None
    omega: float | None = None
    exported: bool = False  # the ONNX export in public/models is this run: time onnxruntime too


def _at_nfe2(key: str, label: str, group: str, run: str) -> BenchRow:
    """A row at the bench's NFE and omega; the label gets ", NFE <n>"."""
    return BenchRow(key, f"{label}, NFE {DEFAULT_NFE}", group, run, DEFAULT_NFE, DEFAULT_OMEGA)


def default_rows() -> list[BenchRow]:
    w, n = DEFAULT_OMEGA, DEFAULT_NFE
    rows = [BenchRow("real", "Real (test motions)", "real", None)]
    rows += [BenchRow(f"mlct-nfe{k}", f"MLCT, NFE {k}", "mlct", MAIN_RUN, k, w, exported=True)
             for k in NFE_VALUES]
    rows += [
        _at_nfe2("mlct-v3-nfe2", "v3 model (ct_cpu_v3: caption's reference in the unconditional branch, EMA "
                 "target)", "history", "ct_cpu_v3"),
        # the two stage-2 switches of v4 one at a time, on the shipped recipe's autoencoder and budget
        _at_nfe2("v4-ema-target", "Empty-prompt reference, EMA target (ct_cpu_v4)", "ablation", "ct_cpu_v4"),
        _at_nfe2("v4-no-cluster", "Shipped recipe without clustering guidance", "ablation",
                 "ct_cpu_v4_student_nocluster"),
        _at_nfe2("v5-gi", "Guidance interval (CFG-format target only for t <= 0.6, ct_cpu_v5_gi)", "ablation",
                 "ct_cpu_v5_gi"),
        _at_nfe2("v5-ae-v4", "Shipped recipe on the longer-trained autoencoder (ae_cpu_v4 latents, "
                 "ct_cpu_v5)", "ablation", "ct_cpu_v5"),
        _at_nfe2("v5-dec6", "ct_cpu_v5 decoded by the grown decoder (ae_cpu_v5_half, ct_cpu_v5_dec6)",
                 "ablation", "ct_cpu_v5_dec6"),
        _at_nfe2("v6", "ct_cpu_v5 trained on 40 min for the grown decoder (ct_cpu_v6)", "ablation",
                 "ct_cpu_v6"),
        _at_nfe2("v7", "ct_cpu_v6 trained on 40 min (ct_cpu_v7), decoded by ae_cpu_v5_half", "ablation",
                 "ct_cpu_v7"),
        _at_nfe2("v4-student", "v4 model (ct_cpu_v4_student, ae_cpu_v3 latents; shipped until ct_cpu_v6)",
                 "history", "ct_cpu_v4_student"),
        _at_nfe2("mlct-v2-nfe2", "v2 model (ct_cpu_v2: 50.7 mm autoencoder, uniform stage-1 sampling)",
                 "history", "ct_cpu_v2"),
        _at_nfe2("mlct-v1-nfe2", "v1 model (ct_cpu: 64 mm autoencoder, uniform sampling, K = 128)", "history",
                 "ct_cpu"),
        _at_nfe2("mlct-bal-nfe2", "v1 autoencoder + action-balanced sampling, K = 512 (ct_cpu_bal, 4,710 "
                 "steps)", "history", "ct_cpu_bal"),
        # the baseline on the latents, dictionary, balancing and budget of v5 (configs/ablations/)
        BenchRow("ld5-10", "Latent diffusion (ld_cpu_v5), 10 DDIM steps", "baseline", "ld_cpu_v5", 10, w),
        BenchRow("ld5-50", "Latent diffusion (ld_cpu_v5), 50 DDIM steps", "baseline", "ld_cpu_v5", 50, w),
        BenchRow("ld-10", "Latent diffusion, 10 DDIM steps", "baseline", "ld_cpu", 10, w),
        BenchRow("ld-50", "Latent diffusion, 50 DDIM steps", "baseline", "ld_cpu", 50, w),
        _at_nfe2("mlct-short", "MLCT, short budget (ablation reference)", "ablation", SHORT_RUN),
        # configs/ablations/ct_cpu_vanilla.yaml: vanilla consistency training is MLCT with the CFG-format
        # target off, so one run serves both the "vanilla CT" row and the "CFG-format target off" ablation.
        _at_nfe2("vanilla-ct", "Vanilla CT (CFG-format target off)", "ablation", "ct_cpu_vanilla"),
        _at_nfe2("ablation-kl", "KL-VAE latent instead of quantization", "ablation", "ct_cpu_kl"),
        _at_nfe2("ablation-no-cluster", "No clustering guidance", "ablation", "ct_cpu_nocluster"),
    ]
    rows += [BenchRow(f"omega-{o:g}", f"MLCT, omega {o:g}, NFE {n}", "omega", MAIN_RUN, n, o, exported=True)
             for o in OMEGA_VALUES]
    rows += [BenchRow(f"clusters-{k}", f"MLCT short, K = {k} clusters, NFE {n}", "clusters",
                      SHORT_RUN if k == 128 else f"{SHORT_RUN}_k{k}", n, w) for k in K_VALUES]
    return rows
