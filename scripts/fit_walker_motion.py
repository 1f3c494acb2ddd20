#!/usr/bin/env python3
"""Fits the learned walker prediction of the safety filter (bench::walker_motion): one
gradient-boosted regression tree ensemble per output (along and across per horizon, minus the
constant-velocity walk) on the rows of the `walker_motion_data` example of `bench`, and
writes the model file that `[shield] walker_model` reads.

Needs numpy and scikit-learn (not the project's other Python needs). Every tree is walked
again here in the way the Rust side walks it (a feature at most the threshold goes left), and
the script stops if that differs from scikit-learn's own prediction.

Usage:
  fit_walker_motion.py TRAIN.csv OUT.json [--held-out ROWS.csv] [--trees 200] [--leaves 31]
      [--rate 0.1] [--seed 0]
"""

import argparse
import csv
import json
import sys

import numpy as np
from sklearn.ensemble import HistGradientBoostingRegressor


def read(path):
    """Feature names, target names, features and targets of the rows in `path`: features
    are the columns after `layout,run` up to the first `along_` column."""
    with open(path, newline="") as f:
        reader = csv.reader(f)
        header = next(reader, [])
        if header[:2] != ["layout", "run"]:
            sys.exit(f"{path}: the header must start with layout,run")
        first_target = next((i for i, c in enumerate(header) if c.startswith("along_")), None)
        if first_target is None:
            sys.exit(f"{path}: no target column (along_*)")
        rows = []
        for line, row in enumerate(reader, start=2):
            try:
                rows.append([float(v) for v in row[2:]])
            except ValueError as e:
                sys.exit(f"{path}, line {line}: {e}")
    data = np.asarray(rows, dtype=np.float64)
    if data.size == 0 or not np.isfinite(data).all():
        sys.exit(f"{path}: no rows, or a value that is not finite")
    k = first_target - 2
    return header[2:first_target], header[first_target:], data[:, :k], data[:, k:]


def horizons(targets):
    """The horizons (s) of the target names along_Ts, across_Ts, ..."""
    out = []
    for i in range(0, len(targets), 2):
        along, across = targets[i], targets[i + 1]
        t = along[len("along_") : -1]
        if across != f"across_{t}s":
            sys.exit(f"targets {along} and {across} do not pair")
        out.append(float(t))
    return out


def export(model):
    """The trees of a fitted HistGradientBoostingRegressor in the model file's form."""
    trees = []
    for (predictor,) in model._predictors:
        nodes = predictor.nodes
        leaf = nodes["is_leaf"].astype(bool)
        trees.append(
            {
                "feature": [-1 if l else int(f) for l, f in zip(leaf, nodes["feature_idx"])],
                "threshold": [0.0 if l else float(t) for l, t in zip(leaf, nodes["num_threshold"])],
                "left": [0 if l else int(c) for l, c in zip(leaf, nodes["left"])],
                "right": [0 if l else int(c) for l, c in zip(leaf, nodes["right"])],
                "value": [float(v) if l else 0.0 for l, v in zip(leaf, nodes["value"])],
            }
        )
    baseline = float(np.ravel(model._baseline_prediction)[0])
    return {"baseline": baseline, "trees": trees}


def walk(output, x):
    """The exported output at the rows `x`, walked as the Rust side walks it (in float32)."""
    x = x.astype(np.float32)
    total = np.full(len(x), np.float32(output["baseline"]), dtype=np.float32)
    for tree in output["trees"]:
        feature = np.asarray(tree["feature"])
        threshold = np.asarray(tree["threshold"], dtype=np.float32)
        left, right = np.asarray(tree["left"]), np.asarray(tree["right"])
        value = np.asarray(tree["value"], dtype=np.float32)
        node = np.zeros(len(x), dtype=np.int64)
        while True:
            inner = feature[node] >= 0
            if not inner.any():
                break
            rows = np.nonzero(inner)[0]
            go_left = x[rows, feature[node[rows]]] <= threshold[node[rows]]
            node[rows] = np.where(go_left, left[node[rows]], right[node[rows]])
        total += value[node]
    return total


def errors(hs, x, y, outputs):
    """Mean distance (m) between the predicted and the true positions per horizon, for the
    model and for the constant-velocity walk (whose residuals are 0)."""
    pred = np.stack([walk(o, x) for o in outputs], axis=1)
    model, cv = [], []
    for h in range(len(hs)):
        a, c = 2 * h, 2 * h + 1
        model.append(float(np.mean(np.hypot(pred[:, a] - y[:, a], pred[:, c] - y[:, c]))))
        cv.append(float(np.mean(np.hypot(y[:, a], y[:, c]))))
    return model, cv


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("train")
    parser.add_argument("out")
    parser.add_argument("--held-out", help="rows to report the fit on (e.g. the validation suite's)")
    parser.add_argument("--trees", type=int, default=200)
    parser.add_argument("--leaves", type=int, default=31)
    parser.add_argument("--rate", type=float, default=0.1)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    features, targets, x, y = read(args.train)
    hs = horizons(targets)
    outputs = []
    for j, name in enumerate(targets):
        model = HistGradientBoostingRegressor(
            max_iter=args.trees,
            max_leaf_nodes=args.leaves,
            learning_rate=args.rate,
            early_stopping=False,
            random_state=args.seed,
        )
        model.fit(x, y[:, j])
        output = export(model)
        walked = walk(output, x[:2000])
        expected = model.predict(x[:2000])
        if not np.allclose(walked, expected, atol=1e-4):
            sys.exit(f"{name}: the exported trees do not give scikit-learn's prediction")
        outputs.append(output)
        print(f"{name}: {len(output['trees'])} trees", file=sys.stderr)
    file = {"features": features, "horizons_s": hs, "outputs": outputs}
    with open(args.out, "w") as f:
        json.dump(file, f, separators=(",", ":"))
    report = {"train_rows": len(x)}
    report["train_error_m"], report["train_constant_velocity_error_m"] = errors(hs, x, y, outputs)
    if args.held_out:
        f2, t2, xh, yh = read(args.held_out)
        if f2 != features or t2 != targets:
            sys.exit(f"{args.held_out}: its columns differ from {args.train}'s")
        report["held_out_rows"] = len(xh)
        report["held_out_error_m"], report["held_out_constant_velocity_error_m"] = errors(
            hs, xh, yh, outputs
        )
    print(json.dumps({k: (np.round(v, 3).tolist() if isinstance(v, list) else v) for k, v in report.items()}))


if __name__ == "__main__":
    main()
