#!/usr/bin/env python3
"""Synthetic Bag-of-Words-like codes for the classifier bench.

Each class has a sparse Dirichlet prototype over a vocabulary of D visual words; an example draws
a view-dependent mixture of its class prototype, a shared background and a confusable class,
samples a few hundred word counts from it, and is L2-normalised (as BoW histograms of object
views are). Non-negative, with real class overlap, deterministic for a seed.

usage: gen_data.py OUT.csv N [--classes 5] [--dim 256] [--seed 0] [--words 150]
"""
import argparse
import numpy as np


def generate(n, classes, dim, seed, words):
    rng = np.random.default_rng(seed)
    # Prototypes are fixed by a separate stream so train and test share them.
    prng = np.random.default_rng(12345)
    protos = prng.dirichlet(np.full(dim, 0.05), size=classes)
    background = prng.dirichlet(np.full(dim, 1.0))
    y = np.arange(n) % classes
    rng.shuffle(y)
    x = np.empty((n, dim))
    for i, c in enumerate(y):
        other = (c + 1 + rng.integers(classes - 1)) % classes
        w = rng.dirichlet([6.0, 2.0, 1.5])
        p = w[0] * protos[c] + w[1] * background + w[2] * protos[other]
        counts = rng.multinomial(rng.integers(words // 2, 2 * words), p)
        x[i] = counts / max(np.linalg.norm(counts), 1e-12)
    return x, y


def write_csv(path, x, y):
    with open(path, "w") as f:
        f.write("label," + ",".join(f"f{k}" for k in range(x.shape[1])) + "\n")
        for xi, yi in zip(x, y):
            f.write(f"{yi}," + ",".join(f"{v:.10g}" for v in xi) + "\n")


if __name__ == "__main__":
    ap = argparse.ArgumentParser()
    ap.add_argument("out")
    ap.add_argument("n", type=int)
    ap.add_argument("--classes", type=int, default=5)
    ap.add_argument("--dim", type=int, default=256)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--words", type=int, default=150)
    a = ap.parse_args()
    x, y = generate(a.n, a.classes, a.dim, a.seed, a.words)
    write_csv(a.out, x, y)
