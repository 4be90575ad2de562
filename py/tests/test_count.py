"""fruitcount.count_fruits from Python: the Gazebo frames, rendered frames of every built-in
scenario, array layouts and dtypes, and every bad input."""

import json
import os
import platform
import subprocess
import sys
import threading

import numpy as np
import pytest

import fruitcount

GAZEBO_TRUTH = {"tomato": {"tomato": 3, "pepper": 0, "eggplant": 0}, "eggplant": {"tomato": 0, "pepper": 0, "eggplant": 8}}


def test_gazebo_frames(gazebo):
    for name, (rgb, depth) in gazebo.items():
        r = fruitcount.count_fruits(rgb, depth)
        assert r.counts == GAZEBO_TRUTH[name], (name, r.fruits)
        assert r.total == sum(GAZEBO_TRUTH[name].values())
        for f in r.fruits:
            assert f.species == name
            x0, y0, x1, y1 = f.bbox
            assert x0 <= f.center_px[0] < x1 and y0 <= f.center_px[1] < y1
            assert 2.0 <= f.depth_m <= 4.0
            assert f.position_m[2] == pytest.approx(f.depth_m)


def test_colour_only_frames_count_as_with_depth(gazebo):
    for name, (rgb, _) in gazebo.items():
        r = fruitcount.count_fruits(rgb)
        assert r.counts == GAZEBO_TRUTH[name], (name, r.fruits)
        # The plane from the cards' width (their depth files, in whole metres, say 3 m); the
        # fruit are placed on it, with no depth of their own.
        assert r.plane_source == "card" and 2.5 <= r.plane_depth_m < 3.5
        assert all(f.depth_m is None and f.position_m[2] == pytest.approx(r.plane_depth_m) for f in r.fruits)
    v = fruitcount.render_bed(14, "west", scenario="eval_4")
    assert fruitcount.count_fruits(v.rgb, None).counts == v.bed_counts
    both = fruitcount.count_fruits_batch([v.rgb, v.rgb], [v.depth, None])
    assert both[0].counts == both[1].counts == v.bed_counts


def test_gazebo_bgr_and_single_fruit(gazebo):
    rgb, depth = gazebo["eggplant"]
    bgr = np.ascontiguousarray(rgb[..., ::-1])
    assert fruitcount.count_fruits(bgr, depth, bgr=True).counts == GAZEBO_TRUTH["eggplant"]
    assert fruitcount.count_fruits(rgb, depth, fruit="Eggplant").counts == {"eggplant": 8}
    assert fruitcount.count_fruits(rgb, depth, fruit="tomato").counts == {"tomato": 0}


@pytest.mark.parametrize("scenario", fruitcount.scenarios())
def test_rendered_beds_of_every_scenario(scenario):
    wrong = []
    for bed in range(1, 28):
        for side in ("west", "east"):
            v = fruitcount.render_bed(bed, side, scenario=scenario, noise_seed=bed)
            got = fruitcount.count_fruits(v.rgb, v.depth).counts
            if got != v.bed_counts:
                wrong.append((bed, side, got, v.bed_counts))
    assert not wrong, wrong


def test_layouts_and_dtypes():
    v = fruitcount.render_bed(14, "west", scenario="eval_4")
    want = {"tomato": 0, "pepper": 2, "eggplant": 2}
    assert v.rgb.shape == (480, 640, 3) and v.rgb.dtype == np.uint8
    assert v.depth.shape == (480, 640) and v.depth.dtype == np.float32
    assert fruitcount.count_fruits(v.rgb, v.depth).counts == want
    # Non-contiguous colour: a view into a bigger buffer, and a Fortran-ordered copy.
    big = np.zeros((480, 700, 4), np.uint8)
    big[:, 30:670, :3] = v.rgb
    assert fruitcount.count_fruits(big[:, 30:670, :3], v.depth).counts == want
    assert fruitcount.count_fruits(np.asfortranarray(v.rgb), np.asfortranarray(v.depth)).counts == want
    # Depth as float64 metres and as uint16 millimetres (ROS 16UC1, 0 = no return).
    assert fruitcount.count_fruits(v.rgb, v.depth.astype(np.float64)).counts == want
    mm = np.nan_to_num(v.depth * 1000.0, nan=0.0).round().astype(np.uint16)
    assert fruitcount.count_fruits(v.rgb, mm).counts == want


def test_batch_matches_single_frames():
    views = [fruitcount.render_bed(b, s, scenario="eval_5") for b in (2, 11, 20) for s in ("west", "east")]
    batch = fruitcount.count_fruits_batch([v.rgb for v in views], [v.depth for v in views])
    assert [r.counts for r in batch] == [fruitcount.count_fruits(v.rgb, v.depth).counts for v in views]
    with pytest.raises(ValueError, match="frame 1: depth: shape"):
        fruitcount.count_fruits_batch([views[0].rgb] * 2, [views[0].depth, views[0].depth[:10]])
    with pytest.raises(ValueError, match="2 depth images for 1 colour images"):
        fruitcount.count_fruits_batch([views[0].rgb], [views[0].depth] * 2)


def test_params_dict_and_file(tmp_path):
    v = fruitcount.render_bed(14, "west", scenario="eval_4")
    defaults = fruitcount.default_params()
    assert defaults["fruit_min_area_px"] == 100.0 and defaults["tomato"]["h_min"] == 170
    assert fruitcount.count_fruits(v.rgb, v.depth, params={"fruit_min_area_px": 10000.0}).total == 0
    # Nested ranges merge field by field: raising the pepper hue floor above pepper's hue.
    assert fruitcount.count_fruits(v.rgb, v.depth, params={"pepper": {"h_min": 31}}).counts["pepper"] == 0
    path = tmp_path / "p.toml"
    path.write_text("fruit_min_area_px = 10000.0\n")
    assert fruitcount.count_fruits(v.rgb, v.depth, params=path).total == 0
    assert fruitcount.count_fruits(v.rgb, v.depth, params=str(path)).total == 0


def test_gil_is_released_while_counting():
    v = fruitcount.render_bed(14, "west", scenario="eval_4")
    rgbs, depths = [v.rgb] * 48, [v.depth] * 48
    ticks = []
    stop = threading.Event()

    def ticker():
        while not stop.is_set():
            ticks.append(1)

    t = threading.Thread(target=ticker)
    t.start()
    try:
        before = len(ticks)
        fruitcount.count_fruits_batch(rgbs, depths)  # tens of milliseconds inside Rust
        during = len(ticks) - before
    finally:
        stop.set()
        t.join()
    # With the GIL held for the whole call the ticker could run at most one switch interval.
    assert during > 1000, during


def test_bad_inputs():
    v = fruitcount.render_bed(14, "west", scenario="eval_4")
    rgb, depth = v.rgb, v.depth
    with pytest.raises(TypeError, match=r"rgb: expected a numpy.ndarray .* got list"):
        fruitcount.count_fruits(rgb.tolist(), depth)
    with pytest.raises(TypeError, match="depth: expected a numpy.ndarray"):
        fruitcount.count_fruits(rgb, [[1.0, 2.0]])
    with pytest.raises(ValueError, match=r"rgb: expected shape \(H, W, 3\), got \(480, 640\)"):
        fruitcount.count_fruits(rgb[..., 0], depth)
    with pytest.raises(ValueError, match=r"rgb: expected shape \(H, W, 3\), got \(480, 640, 4\)"):
        fruitcount.count_fruits(np.zeros((480, 640, 4), np.uint8), depth)
    with pytest.raises(TypeError, match="rgb: expected dtype uint8, got float32"):
        fruitcount.count_fruits(rgb.astype(np.float32), depth)
    with pytest.raises(ValueError, match=r"depth: expected shape \(H, W\), got \(480, 640, 1\)"):
        fruitcount.count_fruits(rgb, depth[..., None])
    with pytest.raises(TypeError, match="depth: expected dtype float32 .* got int32"):
        fruitcount.count_fruits(rgb, np.zeros(depth.shape, np.int32))
    with pytest.raises(ValueError, match=r"depth: shape \(240, 640\) does not match rgb's \(480, 640\)"):
        fruitcount.count_fruits(rgb, depth[:240])
    with pytest.raises(ValueError, match=r"rgb: the image is empty \(0x0\)"):
        fruitcount.count_fruits(np.zeros((0, 0, 3), np.uint8), np.zeros((0, 0), np.float32))
    with pytest.raises(ValueError, match="fruit: unknown fruit \"banana\""):
        fruitcount.count_fruits(rgb, depth, fruit="banana")
    with pytest.raises(TypeError, match="fruit: expected None or a str"):
        fruitcount.count_fruits(rgb, depth, fruit=3)
    with pytest.raises(ValueError, match="params: unknown field `fruit_min_aera_px`"):
        fruitcount.count_fruits(rgb, depth, params={"fruit_min_aera_px": 1.0})
    with pytest.raises(ValueError, match="params: parameter fruit_median_px: a median window must be odd"):
        fruitcount.count_fruits(rgb, depth, params={"fruit_median_px": 4})
    with pytest.raises(FileNotFoundError, match="params: .*nope.toml"):
        fruitcount.count_fruits(rgb, depth, params="nope.toml")
    with pytest.raises(TypeError, match="params: expected None, a dict"):
        fruitcount.count_fruits(rgb, depth, params=[1, 2])
    with pytest.raises(TypeError):
        fruitcount.count_fruits(rgb, depth, "tomato")  # fruit is keyword-only
    with pytest.raises(ValueError, match="bed: "):
        fruitcount.render_bed(28, "west")
    with pytest.raises(ValueError, match="side: "):
        fruitcount.render_bed(1, "north")


def test_repr_and_version():
    v = fruitcount.render_bed(14, "west", scenario="eval_4")
    r = fruitcount.count_fruits(v.rgb, v.depth)
    assert repr(r) == "FrameResult(counts={'tomato': 0, 'pepper': 2, 'eggplant': 2}, total=4)"
    assert repr(r.fruits[0]).startswith("Detection(species='pepper'")
    assert fruitcount.__version__


_COUNT_80_FRAMES = """
import json, fruitcount
frames = [fruitcount.render_bed(b, s, scenario="eval_4", noise_seed=i)
          for i, (b, s) in enumerate([(14, "west"), (5, "east"), (20, "west"), (23, "east")] * 20)]
# 80 frames: the detector's colour table (the vector gather's) is built after 64.
results = fruitcount.count_fruits_batch([f.rgb for f in frames], [f.depth for f in frames])
print(json.dumps({"path": fruitcount.simd_path(),
                  "counts": [r.counts for r in results],
                  "fruits": [[(d.center_px, d.area_px) for d in r.fruits] for r in results]}))
"""


def test_the_wheel_runs_the_vector_path_here_and_the_portable_one_when_forced():
    """The same 80 frames in two processes: the CPU's path (AVX2 on x86-64) and the portable
    code forced by FRUITCOUNT_SIMD=portable; every count and every fruit the same."""
    runs = {}
    for forced in (False, True):
        env = {k: v for k, v in os.environ.items() if k != "FRUITCOUNT_SIMD"}
        if forced:
            env["FRUITCOUNT_SIMD"] = "portable"
        out = subprocess.run(
            [sys.executable, "-c", _COUNT_80_FRAMES], env=env, capture_output=True, text=True, timeout=300
        )
        assert out.returncode == 0, out.stderr
        runs[forced] = json.loads(out.stdout)
    expected = "avx2" if platform.machine().lower() in ("x86_64", "amd64") else "portable"
    assert runs[False]["path"] == expected
    assert runs[True]["path"] == "portable"
    assert runs[False]["counts"] == runs[True]["counts"]
    assert runs[False]["fruits"] == runs[True]["fruits"]
    assert fruitcount.simd_path() == expected
