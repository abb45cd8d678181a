"""The evaluation metrics the straightforward numpy way, on the predictions that
`cargo bench --bench metrics` writes to target/bench-metrics/: a peer to time our Rust
evaluator against, and a check that both compute the same numbers.

Usage: .venv/bin/python benches/metrics_reference.py [DIR] [--repeat N]

DIR holds probs.npy (N x 448 x 448 float32), gts.npy (N x 448 x 448 uint8, > 0 is
foreground) and meta.json (each prediction's category and command, and the Rust report over
`samples` predictions taken cyclically from the N). Per sample, as a Python metrics script
would do it:
  PGM         gt at np.argmax(prob) (numpy's argmax returns the first maximum in
              row-major order, our tie rule),
  Recall@k    any gt among the first k of np.argsort(-prob, kind="stable") (descending
              probability, ties by row-major index: our definition, exactly),
  IoU         sum(pred & gt) / sum(pred | gt) over all samples, pred = prob > threshold,
  centre      gt at (h // 2, w // 2),
  breakdowns  by category and by command length (whitespace words: < 10, 10-19, >= 20).
It checks every hit count and pixel count against the Rust report (exit 1 on any
difference), then prints the median time of the whole evaluation over `samples`
predictions. A second variant ("argpartition") takes the top 1000 with np.argpartition
instead of a full sort, as a faster script might (its ties are arbitrary, so it is timed
but only its agreement is reported). Run it right after the Rust bench, so both are measured
on the same machine state.
"""

import json
import statistics
import sys
import time
from pathlib import Path

import numpy as np


def bucket(command: str) -> str:
    n = len(command.split())
    return "lt10" if n < 10 else ("10to20" if n < 20 else "ge20")


def new_tally(ks, thresholds):
    return {
        "samples": 0,
        "pgm_hits": 0,
        "centre_hits": 0,
        "recall_hits": [0] * len(ks),
        "intersection": [0] * len(thresholds),
        "union": [0] * len(thresholds),
    }


def evaluate(probs, gts, cats, cmds, samples, ks, thresholds, topk="argsort"):
    n, h, w = probs.shape
    kmax = max(ks)
    groups = {"overall": new_tally(ks, thresholds)}
    for i in range(samples):
        j = i % n
        prob = probs[j].ravel()
        gt = gts[j].ravel() > 0
        pgm = bool(gt[np.argmax(prob)])
        if topk == "argsort":
            order = np.argsort(-prob, kind="stable")
        else:
            top = np.argpartition(-prob, kmax)[:kmax]
            order = top[np.argsort(-prob[top], kind="stable")]
        recall = [bool(gt[order[:k]].any()) for k in ks]
        centre = bool(gts[j][h // 2, w // 2] > 0)
        inter, union = [], []
        for t in thresholds:
            pred = prob > t
            inter.append(int(np.count_nonzero(pred & gt)))
            union.append(int(np.count_nonzero(pred | gt)))
        for name in ("overall", "cat:" + cats[j], "len:" + bucket(cmds[j])):
            g = groups.setdefault(name, new_tally(ks, thresholds))
            g["samples"] += 1
            g["pgm_hits"] += pgm
            g["centre_hits"] += centre
            for a, hit in enumerate(recall):
                g["recall_hits"][a] += hit
            for a in range(len(thresholds)):
                g["intersection"][a] += inter[a]
                g["union"][a] += union[a]
    return groups


def rust_tally(scores, ks):
    by_k = {r["k"]: r["hits"] for r in scores["recall"]}
    return {
        "samples": scores["samples"],
        "pgm_hits": scores["pgm_hits"],
        "centre_hits": scores["centre_hits"],
        "recall_hits": [by_k[k] for k in ks],
        "intersection": [s["intersection"] for s in scores["iou"]],
        "union": [s["union"] for s in scores["iou"]],
    }


def main() -> None:
    args = sys.argv[1:]
    repeat = 1
    if "--repeat" in args:
        i = args.index("--repeat")
        repeat = int(args[i + 1])
        del args[i : i + 2]
    default = Path(__file__).resolve().parent.parent / "target" / "bench-metrics"
    folder = Path(args[0]) if args else default
    if not (folder / "meta.json").exists():
        sys.exit(f"no predictions in {folder}: run `cargo bench --bench metrics` first")
    meta = json.loads((folder / "meta.json").read_text())
    probs = np.load(folder / "probs.npy")
    gts = np.load(folder / "gts.npy")
    report = meta["report"]
    ks = report["ks"]
    thresholds = [np.float32(t) for t in report["thresholds"]]
    samples = meta["samples"]
    cats, cmds = meta["categories"], meta["commands"]
    print(
        f"{samples} predictions cycling through {probs.shape[0]} of "
        f"{probs.shape[1]} x {probs.shape[2]}; k {ks}; thresholds {report['thresholds']}"
    )

    times = []
    for _ in range(repeat):
        start = time.perf_counter()
        ours = evaluate(probs, gts, cats, cmds, samples, ks, thresholds)
        times.append(time.perf_counter() - start)

    expected = {"overall": rust_tally(report["overall"], ks)}
    for c in report["by_category"]:
        if c["samples"]:
            expected["cat:" + c["category"]] = rust_tally(c, ks)
    for b in report["by_length"]:
        if b["samples"]:
            expected["len:" + b["bucket"]] = rust_tally(b, ks)
    differences = [
        f"  {name}: python {ours.get(name)} rust {want}"
        for name, want in sorted(expected.items())
        if ours.get(name) != want
    ]
    differences += [f"  {name}: only in python" for name in ours if name not in expected]
    if differences:
        print("DIFFERENT from the Rust report:")
        print("\n".join(differences))
    else:
        print(f"identical to the Rust report ({len(expected)} groups: every hit and pixel count)")
    print(f"  numpy argsort      {statistics.median(times):8.2f} s (median of {repeat})")

    start = time.perf_counter()
    fast = evaluate(probs, gts, cats, cmds, samples, ks, thresholds, topk="argpartition")
    elapsed = time.perf_counter() - start
    agree = fast == ours
    print(
        f"  numpy argpartition {elapsed:8.2f} s (one run; "
        f"{'same counts' if agree else 'counts differ: arbitrary ties'})"
    )
    if differences:
        sys.exit(1)


if __name__ == "__main__":
    main()
