"""Benchmark of the learning core (``tplfd bench learn``): prints figures, asserts nothing.

    tplfd bench learn [--quick]

Sizes are the pipeline's: M = 5 demonstrations of T = 200 points, D = 4 (x, y, z, g), P = 25 lead
frames; K=auto over GMMConfig's auto_range (and, without --quick, against fitting every K at
P = 6). The PyPI peers do the same single-frame work: scikit-learn's GaussianMixture for EM, gmr
for GMR on time.
"""

from __future__ import annotations

import copy
import dataclasses
import time
import warnings

import numpy as np

from tplfd.bench.timing import best_time
from tplfd.learn.config import GMMConfig
from tplfd.learn.grouping import group_redundant
from tplfd.learn.relevance import select_relevant
from tplfd.learn.smoothing import smoothest_path
from tplfd.learn.synthetic import make_task
from tplfd.learn.tpgmm import TPGMM



def _fresh_times(t: np.ndarray):
    """Endless copies of t, each shifted by a few ns, so that TPGMM's GMR cache never hits."""
    k = 0
    while True:
        k += 1
        yield t + k * 1e-9


def _row(label: str, ours: float, peer: float | None = None, peer_name: str = "") -> None:
    line = f"  {label:<46s} {ours * 1e3:10.2f} ms"
    if peer is not None:
        line += f"   {peer_name} {peer * 1e3:9.2f} ms   ours/peer {ours / peer:6.2f}"
    print(line)


def _fit_figures(task, A, b, repeats: int) -> TPGMM:
    import sklearn.mixture

    model = TPGMM(5)
    _row("TP-GMM EM fit, P=25, K=5", best_time(lambda: model.fit(task.data, A, b), repeats))
    print(f"    ({model.report.n_steps} EM steps, converged={model.report.converged})")
    auto = TPGMM("auto")
    lo, hi = auto.config.auto_range
    _row(f"TP-GMM K=auto in ({lo}, {hi}) by BIC, P=25", best_time(lambda: auto.fit(task.data, A, b), 1))
    print(f"    (chose K={auto.n_components} after {len(auto.report.bic)} fits: "
          f"{sorted(auto.report.bic, reverse=True)})")

    single = TPGMM(5)
    X = task.data.reshape(-1, task.data.shape[-1])
    ours = best_time(lambda: single.fit(task.data, A[:, :1], b[:, :1]), repeats)
    steps = single.report.n_steps
    peer = sklearn.mixture.GaussianMixture(5, covariance_type="full", reg_covar=1e-5, tol=0.0,
                                           max_iter=steps, init_params="random_from_data",
                                           random_state=0)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")                      # sklearn warns that it did not converge
        theirs = best_time(lambda: peer.fit(X), repeats)
    _row(f"single-frame EM, K=5, {steps} steps", ours, theirs, "sklearn")
    return model


def _auto_against_every_k(n_frames: int) -> None:
    """K=auto against an EM fit at every K of the range, on the task seen from ``n_frames`` frames."""
    task = make_task(n_demos=5, n_features=1, n_irrelevant=n_frames - 2, n_points=200, seed=0)
    A, b = task.frames()
    auto = TPGMM("auto")
    _row(f"TP-GMM K=auto, P={n_frames}", best_time(lambda: auto.fit(task.data, A, b), 1))
    lo, hi = auto.config.auto_range
    start, scores = time.perf_counter(), {}
    for k in range(hi, lo - 1, -1):
        scores.update(TPGMM(config=GMMConfig(auto_range=(k, k))).fit(task.data, A, b).report.bic)
    _row(f"TP-GMM every K in ({lo}, {hi}), P={n_frames}", time.perf_counter() - start)
    print(f"    (auto chose K={auto.n_components} after {len(auto.report.bic)} fits; "
          f"the smallest BIC of all {len(scores)} is at K={min(scores, key=scores.get)})")


def _reproduce_figures(task, A, b, model: TPGMM, repeats: int) -> None:
    import gmr

    t = task.data[0, :, 0]
    fresh = _fresh_times(t)

    _row("TP-GMR T=200, all 25 frames (GMR on t + fuse)",
         best_time(lambda: model.reproduce(A[0], b[0], next(fresh)), repeats))
    paper = copy.copy(model)
    paper.config = dataclasses.replace(model.config, fusion="gaussian")
    _row(f"TP-GMR T=200, 2 frames cached, {model.config.fusion} fusion",
         *(best_time(lambda m=m: m.reproduce(A[0, :2], b[0, :2], t, frames=[0, 1]), repeats) for m in (model, paper)),
         "the paper's product")
    mu, sigma = model.reproduce(A[0, :2], b[0, :2], t, frames=[0, 1])
    _row("smoothest path within the Gaussians, T=200", best_time(lambda: smoothest_path(mu, sigma, t, 0.5), repeats))

    single = TPGMM(5).fit(task.data, A[:, :1], b[:, :1])
    params = single.to_dict()
    peer = gmr.GMM(5, priors=np.asarray(params["priors"]), means=np.asarray(params["mu"][0][0]),
                   covariances=np.asarray(params["sigma"][0][0]))

    _row("single-frame GMR on t, T=200 (mean + cov)", best_time(lambda: single.condition(next(fresh)), repeats),
         best_time(lambda: peer.predict(np.array([0]), t[:, None]), repeats), "gmr (mean only)")


def main(quick: bool = False) -> None:
    """Print fit, reproduce, grouping and selection times (and the peers' where they exist)."""
    repeats = 2 if quick else 5
    task = make_task(n_demos=5, n_features=1, n_irrelevant=23, n_points=200, seed=0)
    A, b = task.frames()
    print("learn: M=5 demonstrations x T=200 points, D=4, P=25 frames (best of %d)" % repeats)
    model = _fit_figures(task, A, b, repeats)
    if not quick:
        _auto_against_every_k(6)
    _reproduce_figures(task, A, b, model, repeats)
    for n_frames in (100, 1000):
        grouped = make_task(n_features=n_frames // 4, n_irrelevant=n_frames - 2 * (n_frames // 4),
                            n_points=2, noise=0.0002, seed=1)
        _row(f"grouping Algorithm 1, P={n_frames}", best_time(
            lambda: group_redundant(grouped.pos, grouped.ang, grouped.conf), 1 if n_frames > 100 else repeats))
    start = time.perf_counter()
    chosen = select_relevant(model, task.data, A, b, seed=0)
    _row("selection Algorithm 2, P=25 (500 reproductions)", time.perf_counter() - start)
    print(f"    (chose frames {sorted(chosen.tolist())}; the task's are {sorted(task.relevant.tolist())})")
