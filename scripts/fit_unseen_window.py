#!/usr/bin/env python3
"""Measures how much a wider view of the scan memory tells about the false shortcuts of the
free-space assumption: gradient-boosted trees over the square window round each unseen cell
(the `window` column of the `unseen_prior_data` example of `bench`, run with WINDOW_HALF > 0),
over the cell's 13 ray features, and over both, beside the logistic model of
`fit_unseen_prior.py`; scored on held-out layouts (every fifth, as that script holds out),
over all rows and over the cells on ways at most NEAR times the memory's shortest (those the
planner's choices are made among).

Needs numpy and scikit-learn. Prints one line per model and row set: held-out log loss
against the base rate's, and AUC.

Usage:
  fit_unseen_window.py ROWS.csv [--near 1.05] [--trees 300] [--seed 0]
"""

import argparse
import csv
import sys

import numpy as np
from sklearn.ensemble import HistGradientBoostingClassifier

from fit_unseen_prior import auc, fit, log_loss, probability


def read(path):
    """Ray features, the window's cells, labels, layouts and the ratio of each cell's way
    through the memory to the memory's shortest, from the rows in `path`."""
    feats, windows, ys, layouts, ratios = [], [], [], [], []
    with open(path, newline="") as f:
        reader = csv.DictReader(f)
        header = reader.fieldnames or []
        need = ["layout", "step", "label", "memory_m", "shortest_m", "window"]
        missing = [c for c in need if c not in header]
        if missing:
            sys.exit(f"{path}: missing columns {missing} (run the example with WINDOW_HALF > 0)")
        names = header[2 : header.index("label")]
        side = None
        for line, row in enumerate(reader, start=2):
            w = row["window"]
            if side is None:
                side = len(w)
            if len(w) != side or not set(w) <= set("0123"):
                sys.exit(f"{path}, line {line}: the window must hold {side} digits 0-3")
            try:
                feats.append([float(row[c]) for c in names])
                ys.append(float(row["label"]))
                ratios.append(float(row["memory_m"]) / float(row["shortest_m"]))
            except (ValueError, ZeroDivisionError) as e:
                sys.exit(f"{path}, line {line}: {e}")
            windows.append(np.frombuffer(w.encode(), dtype=np.uint8) - ord("0"))
            layouts.append(row["layout"])
    x = np.asarray(feats)
    if not np.isfinite(x).all():
        sys.exit(f"{path}: a feature is not finite")
    return x, np.vstack(windows), np.asarray(ys), layouts, np.asarray(ratios)


def report(name, y, p, base):
    print(
        f"{name:44s} log loss {log_loss(y, p):.4f} (base rate {log_loss(y, base):.4f}) "
        f"AUC {auc(y, p):.3f}",
        flush=True,
    )


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("rows")
    parser.add_argument("--near", type=float, default=1.05)
    parser.add_argument("--trees", type=int, default=300)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    x, window, y, layouts, ratio = read(args.rows)
    names = sorted(set(layouts))
    held = {n for i, n in enumerate(names) if i % 5 == 4}
    test = np.array([n in held for n in layouts])
    print(
        f"# {len(y)} rows of {len(names)} layouts, window of {window.shape[1]} cells; held out "
        f"{len(held)} layouts ({test.sum()} rows)"
    )
    for subset, keep in [("all rows", np.ones(len(y), bool)), (f"near the route (<= {args.near})", ratio <= args.near)]:
        train, held_out = keep & ~test, keep & test
        base = np.full(held_out.sum(), y[train].mean())
        print(f"## {subset}: {train.sum()} rows to fit, {held_out.sum()} held out, {y[held_out].mean():.3f} false shortcuts")
        w, b = fit(x[train], y[train], 1e-3)
        report("13 ray features, logistic", y[held_out], probability(x[held_out], w, b), base)
        for name, data in [
            ("13 ray features, trees", x),
            ("window, trees", window),
            ("window + 13 ray features, trees", np.hstack([window, x])),
        ]:
            model = HistGradientBoostingClassifier(
                max_iter=args.trees, early_stopping=True, random_state=args.seed
            )
            model.fit(data[train], y[train])
            report(name, y[held_out], model.predict_proba(data[held_out])[:, 1], base)


if __name__ == "__main__":
    main()
