"""The click tool against OpenCV's GrabCut, driven by the same scripted clicker on the same
images and ground truth, in one run.

Usage: .venv/bin/python benches/click_region_grabcut_bench.py RNR_DIR [--samples N]
       [--every K] [--clicks C] [--regseg target/release/regseg] [--out FILE.json]

Ours: `regseg clicks` (hidden command) runs the scripted clicker with our engine from an
empty mask and prints every click, the IoU after each and its milliseconds.
Theirs: cv2.grabCut (5 iterations, GC_INIT_WITH_MASK) on the same image, the mask
starting as "probably background" everywhere, each click a definite foreground or
background disk of radius 5 px, the result kept for the next click. Two protocols:
  own      the scripted clicker on GrabCut's own result (the papers' protocol: the next
           click goes at the interior point farthest from the edge of the largest error
           region, positive on a miss, negative on a false region);
  replay   our click sequence, unchanged (the same clicks as ours, exactly).
Printed: mean IoU after 1, 3, 5 and 10 clicks, and the median time per click, for each.
"""

import argparse
import json
import statistics
import subprocess
import sys
import time
from pathlib import Path

import cv2
import numpy as np

CHECKPOINTS = (1, 3, 5, 10)
SEED_RADIUS = 5
ITERATIONS = 5


def next_click(result: np.ndarray, gt: np.ndarray):
    """The scripted clicker: (x, y, positive) or None when result and gt agree."""
    best = None
    for positive, err in ((True, gt & ~result), (False, result & ~gt)):
        n, labels, stats, _ = cv2.connectedComponentsWithStats(
            err.astype(np.uint8), connectivity=4
        )
        for k in range(1, n):
            area = stats[k, cv2.CC_STAT_AREA]
            if best is None or area > best[0]:
                best = (area, positive, labels == k)
    if best is None:
        return None
    _, positive, region = best
    # The image edge counts as an edge: pad with background before the transform.
    padded = np.pad(region.astype(np.uint8), 1)
    dist = cv2.distanceTransform(padded, cv2.DIST_L2, 5)[1:-1, 1:-1]
    y, x = np.unravel_index(int(np.argmax(dist)), dist.shape)
    return float(x) + 0.5, float(y) + 0.5, positive


def iou(a: np.ndarray, b: np.ndarray) -> float:
    union = np.count_nonzero(a | b)
    return 1.0 if union == 0 else np.count_nonzero(a & b) / union


class GrabCut:
    def __init__(self, image: np.ndarray):
        self.image = image
        self.mask = np.full(image.shape[:2], cv2.GC_PR_BGD, np.uint8)
        self.bgd = np.zeros((1, 65), np.float64)
        self.fgd = np.zeros((1, 65), np.float64)

    def click(self, x: float, y: float, positive: bool):
        value = cv2.GC_FGD if positive else cv2.GC_BGD
        cv2.circle(self.mask, (int(x), int(y)), SEED_RADIUS, value, -1)
        t0 = time.perf_counter()
        fg = np.isin(self.mask, (cv2.GC_FGD, cv2.GC_PR_FGD))
        if fg.any() and (~fg).any():
            cv2.grabCut(
                self.image, self.mask, None, self.bgd, self.fgd, ITERATIONS, cv2.GC_INIT_WITH_MASK
            )
        ms = 1000 * (time.perf_counter() - t0)
        return np.isin(self.mask, (cv2.GC_FGD, cv2.GC_PR_FGD)), ms


def run_grabcut(image, gt, clicks, limit):
    """GrabCut with its own scripted clicks (clicks=None) or the given ones."""
    g = GrabCut(image)
    result = np.zeros_like(gt)
    ious, ms = [iou(result, gt)], []
    for k in range(limit):
        if clicks is None:
            c = next_click(result, gt)
            if c is None:
                break
        elif k < len(clicks):
            c = (clicks[k]["x"], clicks[k]["y"], clicks[k]["positive"])
        else:
            break
        result, t = g.click(*c)
        ious.append(iou(result, gt))
        ms.append(t)
    return ious, ms


def at(ious, k):
    return ious[min(k, len(ious) - 1)]


def main() -> None:
    p = argparse.ArgumentParser()
    p.add_argument("rnr")
    p.add_argument("--samples", type=int, default=12)
    p.add_argument("--every", type=int, default=40)
    p.add_argument("--clicks", type=int, default=10)
    p.add_argument("--split", default="regseg_test")
    root = Path(__file__).resolve().parent.parent
    p.add_argument("--regseg", default=str(root / "target" / "release" / "regseg"))
    p.add_argument("--out")
    a = p.parse_args()
    cv2.setNumThreads(1)
    cmd = [
        a.regseg, "clicks", "--rnr", a.rnr, "--split", a.split, "--max-samples", str(a.samples),
        "--every", str(a.every), "--clicks", str(a.clicks), "--threads", "1",
    ]
    ours = json.loads(subprocess.run(cmd, check=True, capture_output=True, text=True).stdout)
    rows = {"ours": ([], []), "grabcut own": ([], []), "grabcut replay": ([], [])}
    for s in ours["samples"]:
        if s["mask"] is None:
            sys.exit(f"{s['token']}: the mask is not a file")
        image = cv2.imread(s["image"], cv2.IMREAD_COLOR)
        gt = cv2.imread(s["mask"], cv2.IMREAD_UNCHANGED)
        if image is None or gt is None:
            sys.exit(f"{s['token']}: cannot read {s['image']} or {s['mask']}")
        gt = (gt if gt.ndim == 2 else gt[..., 0]) > 0
        rows["ours"][0].append(s["ious"])
        rows["ours"][1].extend(s["ms"])
        for name, clicks in (("grabcut own", None), ("grabcut replay", s["clicks"])):
            ious, ms = run_grabcut(image, gt, clicks, a.clicks)
            rows[name][0].append(ious)
            rows[name][1].extend(ms)
        print(
            f"{s['token']}: ours {at(s['ious'], 5):.3f}, grabcut {at(rows['grabcut own'][0][-1], 5):.3f}"
            " after 5 clicks",
            file=sys.stderr,
        )
    n = len(ours["samples"])
    summary = {"samples": n, "clicks": a.clicks, "seed_radius": SEED_RADIUS, "iterations": ITERATIONS}
    print(f"{n} samples of {a.rnr} ({a.split}, every {a.every}-th), from an empty mask")
    print("| method | " + " | ".join(f"IoU after {k}" for k in CHECKPOINTS) + " | ms per click (median) |")
    print("|---|" + "---|" * (len(CHECKPOINTS) + 1))
    for name, (ious, ms) in rows.items():
        means = [statistics.mean(at(i, k) for i in ious) for k in CHECKPOINTS]
        med = statistics.median(ms) if ms else float("nan")
        summary[name] = {"iou_after": dict(zip(map(str, CHECKPOINTS), means)), "ms_per_click": med}
        print(f"| {name} | " + " | ".join(f"{m:.3f}" for m in means) + f" | {med:.1f} |")
    ratio = summary["grabcut own"]["ms_per_click"] / summary["ours"]["ms_per_click"]
    summary["speed_ratio"] = ratio
    print(f"GrabCut takes {ratio:.1f} x our time per click")
    if a.out:
        Path(a.out).write_text(json.dumps(summary, indent=2))


if __name__ == "__main__":
    main()
