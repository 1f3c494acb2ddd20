#!/usr/bin/env python3
"""Fits the scan memory's prior of unseen cells (nav_plan::unseen_prior): a logistic model of
the chance that an unseen cell is a false shortcut, from the rows of the `unseen_prior_data`
example of `bench` (training buildings only).

Holds out every fifth layout to report the fit (log loss and AUC on unseen layouts, against
the base rate), then refits on all rows and prints the `[memory.unseen_prior]` table.

Usage:
  fit_unseen_prior.py ROWS.csv [--cost 3] [--l2 1e-3]
"""

import argparse
import csv
import sys

import numpy as np



def read(path):
    """Feature names, features, labels and layout names of the rows in `path`: the features
    are the columns between `step` and `label`, in the order the model's weights take."""
    xs, ys, layouts = [], [], []
    with open(path, newline="") as f:
        reader = csv.DictReader(f)
        header = reader.fieldnames or []
        if header[:2] != ["layout", "step"] or "label" not in header:
            sys.exit(f"{path}: the header must start with layout,step and hold label")
        features = header[2 : header.index("label")]
        for line, row in enumerate(reader, start=2):
            try:
                xs.append([float(row[c]) for c in features])
                ys.append(float(row["label"]))
            except ValueError as e:
                sys.exit(f"{path}, line {line}: {e}")
            layouts.append(row["layout"])
    x = np.asarray(xs, dtype=np.float64)
    if not np.isfinite(x).all():
        sys.exit(f"{path}: a feature is not finite")
    return features, x, np.asarray(ys), layouts


def fit(x, y, l2, iterations=50):
    """Weights and intercept of an L2-regularised logistic regression (Newton's method)."""
    a = np.hstack([x, np.ones((len(x), 1))])
    w = np.zeros(a.shape[1])
    penalty = l2 * len(x) * np.diag([1.0] * x.shape[1] + [0.0])
    for _ in range(iterations):
        p = 1.0 / (1.0 + np.exp(-np.clip(a @ w, -30, 30)))
        grad = a.T @ (p - y) + penalty @ w
        hess = (a * (p * (1 - p))[:, None]).T @ a + penalty
        step = np.linalg.solve(hess, grad)
        w -= step
        if np.abs(step).max() < 1e-9:
            break
    return w[:-1], w[-1]


def probability(x, weights, bias):
    return 1.0 / (1.0 + np.exp(-np.clip(x @ weights + bias, -30, 30)))


def log_loss(y, p):
    p = np.clip(p, 1e-9, 1 - 1e-9)
    return float(-np.mean(y * np.log(p) + (1 - y) * np.log(1 - p)))


def auc(y, p):
    """Area under the ROC curve (the chance a positive ranks above a negative; ties half)."""
    order = np.argsort(p, kind="mergesort")
    ranks = np.empty(len(p))
    sorted_p = p[order]
    i = 0
    while i < len(p):
        j = i
        while j + 1 < len(p) and sorted_p[j + 1] == sorted_p[i]:
            j += 1
        ranks[order[i : j + 1]] = (i + j) / 2.0 + 1.0
        i = j + 1
    pos = y == 1
    n_pos, n_neg = pos.sum(), (~pos).sum()
    if n_pos == 0 or n_neg == 0:
        return float("nan")
    return float((ranks[pos].sum() - n_pos * (n_pos + 1) / 2.0) / (n_pos * n_neg))


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("rows")
    parser.add_argument("--cost", type=float, default=3.0)
    parser.add_argument("--l2", type=float, default=1e-3)
    args = parser.parse_args()
    features, x, y, layouts = read(args.rows)
    names = sorted(set(layouts))
    held = {n for i, n in enumerate(names) if i % 5 == 4}
    test = np.array([n in held for n in layouts])
    w, b = fit(x[~test], y[~test], args.l2)
    p = probability(x[test], w, b)
    base = np.full(test.sum(), y[~test].mean())
    print(
        f"# {len(y)} rows of {len(names)} layouts, {y.mean():.3f} false shortcuts; held out "
        f"{len(held)} layouts ({test.sum()} rows): log loss {log_loss(y[test], p):.4f} against "
        f"the base rate's {log_loss(y[test], base):.4f}, AUC {auc(y[test], p):.3f}"
    )
    w, b = fit(x, y, args.l2)
    print("[memory.unseen_prior]")
    print(f"cost = {args.cost}")
    print("# " + ", ".join(features))
    print("weights = [" + ", ".join(f"{v:.4f}" for v in w) + "]")
    print(f"bias = {b:.4f}")


if __name__ == "__main__":
    main()
