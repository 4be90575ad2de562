#!/usr/bin/env python3
"""The paper's detector written with OpenCV (cv2, one thread) against fruitcount.count_fruits,
on the same rendered VGA frames, timed the same way (best-of-N medians of whole frames).

Run by hand, not in CI (it needs opencv-python-headless and the fruitcount wheel):

    python3 -m venv /tmp/cmp && /tmp/cmp/bin/pip install opencv-python-headless numpy maturin
    /tmp/cmp/bin/maturin build --release -m py/Cargo.toml -o target/wheels
    /tmp/cmp/bin/pip install target/wheels/fruitcount-*.whl
    /tmp/cmp/bin/python benches/compare_opencv.py [--frames 16] [--repeat 20]

It prints the time per frame of each OpenCV step, of the whole OpenCV pipeline and of
count_fruits, their ratio, and whether the two pipelines' counts agree with the renderer's
truth. ``--hsv-checksums`` prints the checksums of cv2's HSV conversion of all 2^24 colours
that tests/kernels.rs compares with (crates/vision).
"""

import argparse
import statistics
import time

import numpy as np

try:
    import cv2
except ImportError as e:  # pragma: no cover - a hand-run script
    raise SystemExit("this script needs OpenCV: pip install opencv-python-headless") from e

import fruitcount

P = fruitcount.default_params()


def in_range(hsv, r):
    """cv2.inRange with fruitcount's hue wrap-around (h_min > h_max wraps through 0)."""
    lo_s, hi_s, lo_v, hi_v = r["s_min"], r["s_max"], r["v_min"], r["v_max"]
    if r["h_min"] <= r["h_max"]:
        return cv2.inRange(hsv, (r["h_min"], lo_s, lo_v), (r["h_max"], hi_s, hi_v))
    a = cv2.inRange(hsv, (r["h_min"], lo_s, lo_v), (179, hi_s, hi_v))
    b = cv2.inRange(hsv, (0, lo_s, lo_v), (r["h_max"], hi_s, hi_v))
    return cv2.bitwise_or(a, b)


def paper_pipeline(rgb, depth, t):
    """The detector's steps with OpenCV; `t` accumulates seconds per step."""

    def lap(name, start):
        now = time.perf_counter()
        t[name] = t.get(name, 0.0) + now - start
        return now

    s = time.perf_counter()
    hsv = cv2.cvtColor(rgb, cv2.COLOR_RGB2HSV)
    s = lap("cvtColor", s)
    white, green = in_range(hsv, P["white"]), in_range(hsv, P["green"])
    props = cv2.bitwise_or(in_range(hsv, P["propeller_red"]), in_range(hsv, P["propeller_blue"]))
    fruit_masks = [in_range(hsv, P[f]) for f in ("tomato", "pepper", "eggplant")]
    s = lap("inRange x7", s)
    plant = cv2.bitwise_or(white, green)
    k = P["region_dilate_px"]
    region = cv2.dilate(plant, np.ones((1, k), np.uint8))
    region = cv2.dilate(region, np.ones((k, 1), np.uint8))
    region = cv2.medianBlur(region, P["region_median_px"])
    pk = P["propeller_dilate_px"]
    props = cv2.dilate(props, np.ones((pk, pk), np.uint8))
    region = cv2.bitwise_and(region, cv2.bitwise_not(props))
    s = lap("region morphology", s)
    # Nearest plant plane: the same histogram rule as fruitcount (every pixel here).
    valid = (region > 0) & (plant > 0) & (depth > 0)
    d = depth[valid]
    plane = None
    if d.size:
        bins = np.minimum((d / P["plane_bin_m"]).astype(np.int64), 64)
        hist = np.bincount(bins, minlength=65)
        need = max(1, int(np.ceil(P["plane_min_fraction"] * d.size)))
        b = int(np.argmax(hist >= need)) if (hist >= need).any() else None
        if b is not None and b * P["plane_bin_m"] < P["plane_max_depth_m"]:
            plane = float(np.median(d[bins == b]))
    counts = [0, 0, 0]
    if plane is None:
        lap("depth gate", s)
        return counts
    gate = (depth >= plane - P["plane_front_m"]) & (depth <= plane + P["plane_back_m"])
    region = np.where(gate, region, 0).astype(np.uint8)
    s = lap("depth gate", s)
    n, labels, stats, _ = cv2.connectedComponentsWithStats(region, connectivity=8)
    px_m2 = plane * plane / (P["camera"]["fx"] * P["camera"]["fy"])
    small = [c for c in range(1, n) if stats[c, cv2.CC_STAT_AREA] * px_m2 < P["region_min_area_m2"]]
    kept = region
    for c in small:  # usually none: clear them box by box
        x, y, w, h, _ = stats[c]
        box = kept[y : y + h, x : x + w]
        box[labels[y : y + h, x : x + w] == c] = 0
    s = lap("region components", s)
    kernel3 = np.ones((3, 3), np.uint8)
    for i, m in enumerate(fruit_masks):
        m = cv2.bitwise_and(m, kept)
        m = cv2.bitwise_and(m, cv2.bitwise_not(props))
        m = cv2.medianBlur(m, P["fruit_median_px"])
        m = cv2.erode(m, kernel3)
        m = cv2.dilate(m, kernel3)
        s = lap("fruit morphology", s)
        n, labels, stats, _ = cv2.connectedComponentsWithStats(m, connectivity=8)
        for c in range(1, n):
            x, y, w, h, area = stats[c]
            if area < P["fruit_min_area_px"] * (P["reference_depth_m"] / P["plane_max_depth_m"]) ** 2:
                continue  # too small at any admissible depth: skip the depth lookup
            dd = depth[y : y + h, x : x + w][labels[y : y + h, x : x + w] == c]
            dd = dd[dd > 0]
            scale = (P["reference_depth_m"] / float(np.median(dd))) ** 2 if dd.size else 1.0
            if area < P["fruit_min_area_px"] * scale or w * h < P["fruit_min_bbox_px"] * scale:
                continue
            if max(w, h) > P["fruit_max_aspect"] * min(w, h):
                continue
            crop = (labels[max(y - 1, 0) : y + h + 1, max(x - 1, 0) : x + w + 1] == c).astype(np.uint8)
            dist = cv2.distanceTransform(cv2.copyMakeBorder(crop, 1, 1, 1, 1, cv2.BORDER_CONSTANT, 0), cv2.DIST_L2, cv2.DIST_MASK_PRECISE)
            cores = (dist >= P["split_fraction"] * dist.max()).astype(np.uint8)
            nc, _, cstats, _ = cv2.connectedComponentsWithStats(cores, connectivity=8)
            big = int((cstats[1:, cv2.CC_STAT_AREA] >= P["core_min_area_px"]).sum())
            counts[i] += max(1, big)
        s = lap("fruit components + split", s)
    return counts


def hsv_checksums():
    i = np.arange(1 << 24, dtype=np.uint32)
    rgb = np.stack([(i >> 16) & 255, (i >> 8) & 255, i & 255], -1).astype(np.uint8).reshape(4096, 4096, 3)
    hsv = cv2.cvtColor(rgb, cv2.COLOR_RGB2HSV).reshape(-1, 3).astype(np.uint64)
    w = i.astype(np.uint64) * np.uint64(2654435761) + np.uint64(1)
    print(f"cv2 {cv2.__version__}: (sum, weighted sum) per channel H, S, V")
    for c in range(3):
        print(f"  ({int(hsv[:, c].sum())}, {int((hsv[:, c] * w).sum(dtype=np.uint64))}),")


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--frames", type=int, default=16, help="frames to time (beds of eval_4, both sides)")
    ap.add_argument("--repeat", type=int, default=20, help="passes over the frames; the median pass counts")
    ap.add_argument("--hsv-checksums", action="store_true", help="print cv2's HSV checksums and exit")
    a = ap.parse_args()
    if a.hsv_checksums:
        hsv_checksums()
        return
    cv2.setNumThreads(1)
    cases = [(b, s) for b in range(1, 28) for s in ("west", "east")][: a.frames]
    views = [fruitcount.render_bed(b, s, scenario="eval_4", noise_seed=b) for b, s in cases]
    frames = [(v.rgb, v.depth) for v in views]

    agree_cv = sum(paper_pipeline(r, d, {}) == [v.bed_counts[f] for f in ("tomato", "pepper", "eggplant")] for (r, d), v in zip(frames, views))
    agree_fc = sum(fruitcount.count_fruits(r, d).counts == v.bed_counts for (r, d), v in zip(frames, views))

    cv_passes, fc_passes, steps = [], [], []
    for _ in range(a.repeat):
        t = {}
        s = time.perf_counter()
        for r, d in frames:
            paper_pipeline(r, d, t)
        cv_passes.append((time.perf_counter() - s) / len(frames))
        steps.append({k: v / len(frames) for k, v in t.items()})
        s = time.perf_counter()
        for r, d in frames:
            fruitcount.count_fruits(r, d)
        fc_passes.append((time.perf_counter() - s) / len(frames))
    s = time.perf_counter()
    for _ in range(max(1, a.repeat // 4)):
        fruitcount.count_fruits_batch([f[0] for f in frames], [f[1] for f in frames])
    batch = (time.perf_counter() - s) / (max(1, a.repeat // 4) * len(frames))

    cv_ms, fc_ms = statistics.median(cv_passes) * 1e3, statistics.median(fc_passes) * 1e3
    print(f"{len(frames)} rendered 640x480 frames (eval_4), median of {a.repeat} passes, cv2 {cv2.__version__} on 1 thread")
    print("OpenCV steps, ms per frame:")
    for k in steps[0]:
        print(f"  {k:<26} {statistics.median(s[k] for s in steps) * 1e3:7.3f}")
    print(f"OpenCV pipeline             {cv_ms:7.3f} ms/frame   counts right on {agree_cv}/{len(frames)} frames")
    print(f"fruitcount.count_fruits     {fc_ms:7.3f} ms/frame   counts right on {agree_fc}/{len(frames)} frames")
    print(f"ratio OpenCV / fruitcount   {cv_ms / fc_ms:7.2f}x")
    print(f"count_fruits_batch          {batch * 1e3:7.3f} ms/frame on all cores")


if __name__ == "__main__":
    main()
