#!/usr/bin/env python3
"""Classifier bench: gpsort's Laplace GP and SVM against scikit-learn on the same CSV data.

One command (from the workspace root):

    python3 bench/classify/run.py            # n_train = 400, 1600
    python3 bench/classify/run.py --sizes 400 --big   # also n = 6400 (fixed-hyper fit, memory)
    python3 bench/classify/run.py --svm-only --sizes 400,1600,6400   # the SVMs alone (minutes)

For each size it writes train/test CSVs (bench/classify/gen_data.py), then
  * trains `gpsort train --classifier gp` (hyper-parameters by L-BFGS) and scikit-learn's
    GaussianProcessClassifier(ConstantKernel() * RBF()) with its default optimiser, and prints
    both wall times, the ratio and the test log-loss/accuracy of each;
  * times one Laplace fit at fixed hyper-parameters (`gpsort train --hyper`, fit time as
    reported by the command) and single-view prediction latency (examples/latency.rs);
  * trains `gpsort train --classifier svm` (C, gamma by CV) and scikit-learn's
    SVC(C, gamma, probability=True) with the same C and gamma, and prints the fraction of test
    predictions on which they agree (must be >= 99%).
Peak memory is the child's max RSS (os.wait4).
"""
import argparse
import json
import os
import re
import subprocess
import sys
import time

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(os.path.dirname(HERE))
sys.path.insert(0, HERE)


def target_dir():
    return os.environ.get("CARGO_TARGET_DIR", os.path.join(ROOT, "target"))


LAST_CPU = [0.0]


def run(cmd, check=True):
    """Run, returning (wall seconds, stdout, stderr); the child's user+system CPU seconds are
    left in LAST_CPU[0]."""
    t = time.perf_counter()
    before = os.times()
    p = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    out, err = p.communicate()
    wall = time.perf_counter() - t
    after = os.times()
    LAST_CPU[0] = (after.children_user - before.children_user) + (after.children_system - before.children_system)
    if check and p.returncode != 0:
        sys.exit(f"command failed: {' '.join(cmd)}\n{err}")
    return wall, out, err


def load():
    return round(os.getloadavg()[0], 2)


def ece(y, p, bins=15):
    """Expected calibration error of the top-class probability, equal-width bins (as gpsort's)."""
    import numpy as np
    conf = p.max(1)
    hit = (p.argmax(1) == y).astype(float)
    idx = np.minimum((conf * bins).astype(int), bins - 1)
    return float(sum(abs(hit[idx == b].mean() - conf[idx == b].mean()) * np.sum(idx == b)
                     for b in range(bins) if np.any(idx == b)) / len(y))


def log_loss(y, p):
    import numpy as np
    p = np.clip(p[np.arange(len(y)), y], 1e-15, 1.0)
    return float(-np.mean(np.log(p)))


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--sizes", default="400,1600")
    ap.add_argument("--test", type=int, default=1000)
    ap.add_argument("--big", action="store_true", help="also n=6400 (gpsort fixed-hyper fit and memory)")
    ap.add_argument("--no-sklearn-gp", action="store_true")
    ap.add_argument("--sod", type=int, default=0,
                    help="also train on this many views with the subset-of-data approximation (--subset 1600)")
    ap.add_argument("--threads", type=int, default=2,
                    help="gpsort --threads and scikit-learn's BLAS threads (same for both)")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--gp-select", choices=["evidence", "loo"], default="evidence",
                    help="gpsort train --select: hyper-parameters by ML-II, or ML-II then the "
                         "amplitude by the plug-in rule's LOO log-loss")
    ap.add_argument("--no-build", action="store_true", help="use the binaries already built")
    ap.add_argument("--svm-only", action="store_true",
                    help="only the SVM comparison (results in out/results_svm.json)")
    a = ap.parse_args()
    # scikit-learn gets as many BLAS threads as gpsort gets (oversubscribing a busy 2-core
    # machine slows it down badly); must be set before numpy is imported.
    for var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
        os.environ[var] = str(a.threads)
    global np
    import numpy as np
    from gen_data import generate, write_csv

    if not a.no_build:
        subprocess.run(["cargo", "build", "--release", "-q", "-p", "gpsort"], cwd=ROOT, check=True)
        subprocess.run(["cargo", "build", "--release", "-q", "-p", "gpsort-classify", "--example", "latency"],
                       cwd=ROOT, check=True)
    gpsort = os.path.join(target_dir(), "release", "gpsort")
    latency = os.path.join(target_dir(), "release", "examples", "latency")
    import sklearn

    work = os.path.join(HERE, "out")
    os.makedirs(work, exist_ok=True)
    xt, yt = generate(a.test, 5, 256, 999, 150)
    test_csv = os.path.join(work, "test.csv")
    write_csv(test_csv, xt, yt)
    thr = ["--threads", str(a.threads)]
    print(f"# scikit-learn {sklearn.__version__}, 5 classes, 256-D BoW-like codes, "
          f"{a.test} test views, gpsort threads {a.threads}, seed {a.seed}")
    results = []
    for n in [int(s) for s in a.sizes.split(",")]:
        x, y = generate(n, 5, 256, 1 + n, 150)
        train_csv = os.path.join(work, f"train_{n}.csv")
        write_csv(train_csv, x, y)
        row = {"n": n}
        if not a.svm_only:
            row = gp_rows(a, gpsort, latency, work, n, x, y, xt, yt, train_csv, test_csv, thr)
        svm_rows(a, gpsort, work, n, x, y, xt, yt, train_csv, test_csv, row)
        results.append(row)
        print(json.dumps(row), flush=True)
    finish(a, gpsort, work, results, test_csv, thr)


def gp_rows(a, gpsort, latency, work, n, x, y, xt, yt, train_csv, test_csv, thr):
    """gpsort's GP (optimised, then one fixed fit, then latency) and scikit-learn's GPC."""
    from sklearn.gaussian_process import GaussianProcessClassifier
    from sklearn.gaussian_process.kernels import RBF, ConstantKernel
    model = os.path.join(work, f"gp_{n}.model")
    load0 = load()
    wall, _, err = run([gpsort, "train", "--classifier", "gp", "--features", train_csv,
                        "--out", model, "--seed", str(a.seed), "--method", "plugin",
                        "--select", a.gp_select] + thr)
    cpu = LAST_CPU[0]
    m = re.search(r"alpha = ([0-9.e+-]+), beta = ([0-9.e+-]+)", err)
    alpha, beta = float(m.group(1)), float(m.group(2))
    evals = re.search(r"(\d+) evaluations", err).group(1)
    row = {"n": n, "threads": a.threads, "load_before": load0, "gpsort_train_s": wall,
           "gpsort_train_cpu_s": cpu, "gpsort_evals": int(evals), "alpha": alpha, "beta": beta,
           "gp_select": a.gp_select}
    m = re.search(r"LOO plug-in log-loss ([0-9.]+) at the evidence optimum \(([0-9.,e+-]+)\), "
                  r"([0-9.]+) chosen; (\d+) Laplace fits", err)
    if m:
        row["loo"] = {"at_evidence": float(m.group(1)),
                      "evidence_alpha_beta": [float(v) for v in m.group(2).split(",")],
                      "chosen": float(m.group(3)), "fits": int(m.group(4))}
    for method in ["mc", "gh", "meanfield", "plugin"]:
        _, out, _ = run([gpsort, "evaluate", "--model", model, "--features", test_csv, "--json",
                         "--method", method] + thr)
        ours = json.loads(out)["metrics"]
        row[f"gpsort_logloss_{method}"] = ours["log_loss"]
        row[f"gpsort_ece_{method}"] = ours["ece"]
        row["gpsort_acc"] = ours["accuracy"]
    row["gpsort_logloss"] = row["gpsort_logloss_plugin"]  # the default rule
    # One Laplace fit at the optimum (time reported by the command, excludes CSV parsing).
    fixed = os.path.join(work, f"gp_{n}_fixed.model")
    _, _, err = run([gpsort, "train", "--features", train_csv, "--out", fixed,
                     "--hyper", f"{alpha},{beta}"] + thr)
    row["gpsort_one_fit_s"] = float(re.search(r"train: ([0-9.]+) s", err).group(1))
    row["gpsort_one_fit_cpu_s"] = LAST_CPU[0]
    _, out, _ = run([latency, model, test_csv, "200"])
    lat = json.loads(out)
    row["predict_one_view_s"] = lat["median_s"]
    row["latency"] = lat
    if not a.no_sklearn_gp:
        gpc = GaussianProcessClassifier(ConstantKernel() * RBF(), random_state=0)
        row["sklearn_load_before"] = load()
        t = time.perf_counter()
        c0 = time.process_time()
        gpc.fit(x, y)
        row["sklearn_train_s"] = time.perf_counter() - t
        row["sklearn_train_cpu_s"] = time.process_time() - c0
        p = gpc.predict_proba(xt)
        row["sklearn_logloss"] = log_loss(yt, p)
        row["sklearn_ece"] = ece(yt, p)
        row["sklearn_kernels"] = [str(e.kernel_) for e in gpc.base_estimator_.estimators_]
        row["sklearn_acc"] = float(np.mean(p.argmax(1) == yt))
        row["speedup"] = row["sklearn_train_s"] / row["gpsort_train_s"]
        row["speedup_cpu"] = row["sklearn_train_cpu_s"] / row["gpsort_train_cpu_s"]
    return row


def svm_rows(a, gpsort, work, n, x, y, xt, yt, train_csv, test_csv, row):
    """gpsort's SVM (C, γ by CV, then timed at them) against SVC with the same C, γ."""
    from sklearn.svm import SVC
    # SVM: ours with CV-chosen C, gamma; scikit-learn with the same.
    row["svm_load_before"] = load()
    svm_model = os.path.join(work, f"svm_{n}.model")
    wall, _, err = run([gpsort, "train", "--classifier", "svm", "--features", train_csv,
                        "--out", svm_model, "--seed", str(a.seed)])
    m = re.search(r"C = ([0-9.e+-]+), gamma = ([0-9.e+-]+)", err)
    c, gamma = float(m.group(1)), float(m.group(2))
    # Time our SVM at fixed C, gamma too (the CV search is not in scikit-learn's time).
    wall_fixed, _, err = run([gpsort, "train", "--classifier", "svm", "--features", train_csv,
                              "--out", svm_model, "--hyper", f"{c},{gamma}", "--seed", str(a.seed)])
    # The fit alone, as the command reports it (the wall time includes reading the CSV).
    row["gpsort_svm_fit_s"] = float(re.search(r"train: ([0-9.]+) s", err).group(1))
    probs = os.path.join(work, f"svm_{n}_probs.csv")
    run([gpsort, "predict", "--model", svm_model, "--features", test_csv, "--out", probs])
    pred = np.loadtxt(probs, delimiter=",", skiprows=1, usecols=1, dtype=int)
    svc = SVC(C=c, gamma=gamma, probability=True, random_state=0)
    t = time.perf_counter()
    svc.fit(x, y)
    row["sklearn_svc_s"] = time.perf_counter() - t
    sk_pred = svc.predict(xt)
    ps = np.loadtxt(probs, delimiter=",", skiprows=1, usecols=range(2, 7))
    row.update({"svm_C": c, "svm_gamma": gamma, "gpsort_svm_cv_s": wall, "gpsort_svm_s": wall_fixed,
                "svm_agreement": float(np.mean(pred == sk_pred)),
                "svm_proba_max_abs_diff": float(np.max(np.abs(ps - svc.predict_proba(xt)))),
                "gpsort_svm_logloss": log_loss(yt, ps), "sklearn_svc_logloss": log_loss(yt, svc.predict_proba(xt))})


def finish(a, gpsort, work, results, test_csv, thr):
    """The optional big and subset-of-data rows, the tables, and the results file."""
    from gen_data import generate, write_csv
    if a.svm_only:
        print("\n| n | gpsort SVM: CV search s / at fixed C, γ: command s, fit s | sklearn SVC fit s | "
              "speed-up of the fit | agreement | largest probability difference | log-loss gpsort / sklearn |")
        print("|---|---|---|---|---|---|---|")
        for r in results:
            print(f"| {r['n']} | {r['gpsort_svm_cv_s']:.2f} / {r['gpsort_svm_s']:.2f}, {r['gpsort_svm_fit_s']:.2f} | "
                  f"{r['sklearn_svc_s']:.2f} | {r['sklearn_svc_s'] / r['gpsort_svm_fit_s']:.1f}x | "
                  f"{100 * r['svm_agreement']:.1f}% | "
                  f"{r['svm_proba_max_abs_diff']:.4f} | {r['gpsort_svm_logloss']:.4f} / {r['sklearn_svc_logloss']:.4f} |")
        with open(os.path.join(work, "results_svm.json"), "w") as f:
            json.dump(results, f, indent=1)
        return
    if a.big:
        n = 6400
        x, y = generate(n, 5, 256, 1 + n, 150)
        train_csv = os.path.join(work, f"train_{n}.csv")
        write_csv(train_csv, x, y)
        alpha, beta = (results[-1]["alpha"], results[-1]["beta"]) if results else (3.0, 0.5)
        cmd = [gpsort, "train", "--features", train_csv, "--out", os.path.join(work, "gp_6400_fixed.model"),
               "--hyper", f"{alpha},{beta}"] + thr
        t = time.perf_counter()
        p = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
        _, status, ru = os.wait4(p.pid, 0)
        err = p.stderr.read()
        row = {"n": n, "gpsort_one_fit_s": float(re.search(r"train: ([0-9.]+) s", err).group(1)),
               "wall_s": time.perf_counter() - t, "max_rss_mib": ru.ru_maxrss / 1024.0}
        print(json.dumps(row), flush=True)
        results.append(row)
    if a.sod:
        n = a.sod
        x, y = generate(n, 5, 256, 1 + n, 150)
        train_csv = os.path.join(work, f"train_{n}.csv")
        write_csv(train_csv, x, y)
        model = os.path.join(work, f"gp_{n}_sod.model")
        wall, _, err = run([gpsort, "train", "--features", train_csv, "--out", model, "--subset", "1600",
                            "--seed", str(a.seed)] + thr)
        _, out, _ = run([gpsort, "evaluate", "--model", model, "--features", test_csv, "--json"] + thr)
        ours = json.loads(out)["metrics"]
        row = {"n": n, "approximation": "subset of data, 1600 stratified views", "gpsort_train_s": wall,
               "gpsort_logloss": ours["log_loss"], "gpsort_acc": ours["accuracy"]}
        print(json.dumps(row), flush=True)
        results.append(row)
    print("\n| n | gpsort GP train s (CPU) | sklearn GPC train s (CPU) | speed-up wall (CPU) | log-loss gpsort plug-in / MC / sklearn | ECE plug-in / MC | one fit s | predict 1 view ms: summary / full | SVM agreement |")
    print("|---|---|---|---|---|---|---|---|---|")
    for r in results:
        if "gpsort_one_fit_s" not in r or "svm_agreement" not in r:
            continue
        sk = r.get("sklearn_train_s", float("nan"))
        skc = r.get("sklearn_train_cpu_s", float("nan"))
        lat = r["latency"]
        print(f"| {r['n']} | {r['gpsort_train_s']:.2f} ({r['gpsort_train_cpu_s']:.2f}) | {sk:.2f} ({skc:.2f}) | "
              f"{r.get('speedup', float('nan')):.1f}x ({r.get('speedup_cpu', float('nan')):.1f}x) | "
              f"{r['gpsort_logloss_plugin']:.4f} / {r['gpsort_logloss_mc']:.4f} / {r.get('sklearn_logloss', float('nan')):.4f} | "
              f"{r['gpsort_ece_plugin']:.3f} / {r['gpsort_ece_mc']:.3f} | {r['gpsort_one_fit_s']:.3f} | "
              f"{1e3 * lat.get('summary_median_s', float('nan')):.3f} / {1e3 * lat.get('full_median_s', float('nan')):.3f} | "
              f"{100 * r['svm_agreement']:.1f}% |")
    name = "results.json" if a.gp_select == "evidence" else f"results_{a.gp_select}.json"
    with open(os.path.join(work, name), "w") as f:
        json.dump(results, f, indent=1)


if __name__ == "__main__":
    main()
