#!/usr/bin/env python3
"""Log-loss of gpsort's GP against scikit-learn's GPC, view by view, with a paired bootstrap.

The bench (run.py) reports one log-loss per classifier on 1000 test views. At n = 6400 the two
differ by less than their noise; this measures the difference with its uncertainty, on the
bench's test views and on a larger fresh test set, without re-running scikit-learn's 87-minute
optimisation: scikit-learn's one-vs-rest machines are refitted at the kernels its optimiser
found (as run.py printed them, `sklearn_kernels`, three significant digits), `optimizer=None`,
and gpsort's model is the one the bench saved.

    python3 bench/classify/refit_compare.py --results R.json --train T.csv --test TEST.csv \\
        --model GP.model [--fresh 10000] [--seed 7] [--threads 2] [--cache DIR]

With --cache, scikit-learn's probabilities on each test set are saved in DIR (and gpsort's next
to them), and a later run with the same kernels and sets loads them instead of refitting: the
way to compare several gpsort models against the same scikit-learn predictions.
"""
import argparse
import json
import os
import re
import subprocess
import sys
import tempfile
import time

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(os.path.dirname(HERE))
sys.path.insert(0, HERE)


def parse_kernel(text):
    """'6.14**2 * RBF(length_scale=1.71)' -> ConstantKernel(6.14**2) * RBF(1.71), fixed."""
    from sklearn.gaussian_process.kernels import RBF, ConstantKernel
    m = re.fullmatch(r"([0-9.e+-]+)\*\*2 \* RBF\(length_scale=([0-9.e+-]+)\)", text.strip())
    if not m:
        sys.exit(f"cannot read the kernel {text!r}")
    amp, ls = float(m.group(1)), float(m.group(2))
    return ConstantKernel(amp ** 2, "fixed") * RBF(ls, "fixed")


def fit_ovr(kernels, x, y):
    """One-vs-rest binary Laplace GPCs, one fixed kernel per class."""
    from sklearn.gaussian_process import GaussianProcessClassifier
    models = []
    for k, kern in enumerate(kernels):
        g = GaussianProcessClassifier(kern, optimizer=None, random_state=0)
        models.append(g.fit(x, (y == k).astype(int)))
    return models


def ovr_proba(models, xt):
    """Rows normalised, as GaussianProcessClassifier's one-vs-rest predict_proba does."""
    import numpy as np
    p = np.stack([g.predict_proba(xt)[:, 1] for g in models], 1)
    return p / p.sum(1, keepdims=True)


def gpsort_proba(gpsort, model, test_csv, threads):
    import numpy as np
    with tempfile.TemporaryDirectory() as d:
        out = os.path.join(d, "p.csv")
        subprocess.run([gpsort, "predict", "--model", model, "--features", test_csv, "--out", out,
                        "--threads", str(threads)], check=True, capture_output=True)
        return np.loadtxt(out, delimiter=",", skiprows=1, usecols=range(2, 7))


def paired(y, p_ours, p_sk, seed, reps=10000):
    """Mean per-view log-loss of each, their difference and its 95% bootstrap interval."""
    import numpy as np
    idx = np.arange(len(y))
    lo = -np.log(np.clip(p_ours[idx, y], 1e-15, 1.0))
    ls = -np.log(np.clip(p_sk[idx, y], 1e-15, 1.0))
    d = lo - ls
    rng = np.random.default_rng(seed)
    boot = np.array([d[rng.integers(0, len(d), len(d))].mean() for _ in range(reps)])
    return {"views": len(y), "gpsort_logloss": float(lo.mean()), "sklearn_logloss": float(ls.mean()),
            "difference": float(d.mean()), "ci95": [float(np.quantile(boot, 0.025)),
                                                    float(np.quantile(boot, 0.975))],
            "gpsort_acc": float(np.mean(p_ours.argmax(1) == y)),
            "sklearn_acc": float(np.mean(p_sk.argmax(1) == y))}


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--results", required=True, help="run.py's results.json with the n row")
    ap.add_argument("--n", type=int, default=6400)
    ap.add_argument("--train", required=True)
    ap.add_argument("--test", required=True)
    ap.add_argument("--model", required=True, help="gpsort's GP model of the same run")
    ap.add_argument("--fresh", type=int, default=10000, help="views of a fresh test set (0: none)")
    ap.add_argument("--seed", type=int, default=7)
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--cache", help="directory for scikit-learn's (and gpsort's) probabilities")
    a = ap.parse_args()
    for var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
        os.environ[var] = str(a.threads)
    import numpy as np
    from gen_data import generate, write_csv
    gpsort = os.path.join(os.environ.get("CARGO_TARGET_DIR", os.path.join(ROOT, "target")),
                          "release", "gpsort")
    row = next(r for r in json.load(open(a.results)) if r["n"] == a.n and "sklearn_kernels" in r)
    kernels = [parse_kernel(k) for k in row["sklearn_kernels"]]
    print(f"# seed {a.seed}; scikit-learn kernels {row['sklearn_kernels']}", flush=True)

    def load(path):
        m = np.loadtxt(path, delimiter=",", skiprows=1)
        return m[:, 1:], m[:, 0].astype(int)

    x, y = load(a.train)
    sets = [("bench test", a.test)]
    tmp = tempfile.TemporaryDirectory()
    if a.fresh:
        xf, yf = generate(a.fresh, 5, 256, 1_000_003 + a.seed, 150)
        fresh = os.path.join(tmp.name, "fresh.csv")
        write_csv(fresh, xf, yf)
        sets.append((f"fresh test ({a.fresh} views, data seed {1_000_003 + a.seed})", fresh))
    out = {"n": a.n, "kernels": row["sklearn_kernels"], "model": a.model, "sets": {}}
    models = None
    if a.cache:
        os.makedirs(a.cache, exist_ok=True)
        with open(os.path.join(a.cache, "kernels.json"), "w") as f:
            json.dump({"kernels": row["sklearn_kernels"], "train": a.train}, f)
    for s_i, (name, path) in enumerate(sets):
        xt, yt = load(path)
        cached = os.path.join(a.cache, f"sklearn_{s_i}.npy") if a.cache else None
        if cached and os.path.exists(cached):
            p_sk, t_sk = np.load(cached), None
            print(f"{name}: scikit-learn's probabilities from {cached}", flush=True)
        else:
            if models is None:
                t = time.perf_counter()
                models = fit_ovr(kernels, x, y)
                out["sklearn_refit_s"] = time.perf_counter() - t
                print(f"refit in {out['sklearn_refit_s']:.1f} s", flush=True)
            t = time.perf_counter()
            p_sk = ovr_proba(models, xt)
            t_sk = time.perf_counter() - t
            if cached:
                np.save(cached, p_sk)
        p_ours = gpsort_proba(gpsort, a.model, path, a.threads)
        if a.cache:
            np.save(os.path.join(a.cache, f"gpsort_{s_i}_{os.path.basename(a.model)}.npy"), p_ours)
        r = paired(yt, p_ours, p_sk, a.seed)
        r["sklearn_predict_s"] = t_sk
        out["sets"][name] = r
        print(name, json.dumps(r), flush=True)
    print(json.dumps(out))


if __name__ == "__main__":
    main()
