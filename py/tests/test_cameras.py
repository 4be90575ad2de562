"""Camera profiles from Python: render_bed(camera=, velocity=), run_mission(camera=), the
evaluation settings' camera, and their bad inputs."""

from pathlib import Path

import numpy as np
import pytest

import fruitcount

CAMERAS = Path(__file__).resolve().parents[2] / "data" / "cameras"


def test_the_ideal_camera_is_todays_and_a_harsh_one_still_counts():
    today = fruitcount.render_bed(14, "west", scenario="eval_4")
    for ideal in ("ideal", str(CAMERAS / "ideal.toml"), CAMERAS / "ideal.toml", {}):
        v = fruitcount.render_bed(14, "west", scenario="eval_4", camera=ideal)
        assert np.array_equal(v.rgb, today.rgb)
    # Darker, warmer, defocused, moving: the frame changes, the count does not.
    camera = {"exposure_gain": 0.6, "white_balance": [1.15, 1.0, 0.87], "defocus_sigma_px": 1.5,
              "exposure_time_s": 0.05}
    v = fruitcount.render_bed(14, "west", scenario="eval_4", camera=camera, velocity=(0.0, 1.4, 0.0))
    assert not np.array_equal(v.rgb, today.rgb)
    assert v.rgb.mean() < 0.8 * today.rgb.mean()
    got = fruitcount.count_fruits(v.rgb, v.depth)
    assert got.counts == v.bed_counts
    # And without its depth.
    assert fruitcount.count_fruits(v.rgb).counts == v.bed_counts


def test_a_realsense_frame_has_the_sensors_size():
    v = fruitcount.render_bed(14, "west", scenario="eval_4", camera="realsense_d435")
    assert v.rgb.shape == (480, 848, 3) and v.depth.shape == (480, 848)


def test_bad_cameras_are_clear_errors(tmp_path):
    with pytest.raises(ValueError, match="camera `fisheye` is neither a shipped profile"):
        fruitcount.render_bed(14, "west", camera="fisheye")
    with pytest.raises(ValueError, match="camera: unknown field `shutter`"):
        fruitcount.render_bed(14, "west", camera={"shutter": 1})
    with pytest.raises(ValueError, match="`exposure_gain` must be positive"):
        fruitcount.render_bed(14, "west", camera={"exposure_gain": -1})
    bad = tmp_path / "neg.toml"
    bad.write_text("name = 'x'\nexposure_time_s = -0.01\n")
    with pytest.raises(ValueError, match="line 2: `exposure_time_s` must be 0..=1 seconds"):
        fruitcount.run_mission("Tomato 14", scenario="eval_4", camera=bad)
    with pytest.raises(TypeError, match="camera: expected None, a profile name or file, or a dict"):
        fruitcount.render_bed(14, "west", camera=3)


def test_a_mission_and_an_evaluation_fly_with_a_camera():
    m = fruitcount.run_mission("Pepper 8 27", scenario="eval_3", camera="realsense_d435")
    assert m.count == m.truth
    one = fruitcount.fly_scheduled(5, 0, settings={"camera": {"exposure_gain": 0.6}})
    assert '"camera":{"exposure_gain":0.6' in one.replace(" ", "")


def test_a_frame_says_how_its_plane_was_placed_and_what_was_corrected():
    today = fruitcount.render_bed(14, "west", scenario="eval_4")
    r = fruitcount.count_fruits(today.rgb, today.depth)
    assert (r.plane_source, r.white_gains) == ("depth", None)
    colour = fruitcount.count_fruits(today.rgb)
    assert colour.plane_source == "card" and abs(colour.plane_depth_m / 2.95 - 1) < 0.04
    assert fruitcount.count_fruits(today.rgb, params={"card_width_m": 0.0}).plane_source == "reference"
    dark = fruitcount.render_bed(14, "west", scenario="eval_4", camera={"exposure_gain": 0.6})
    r = fruitcount.count_fruits(dark.rgb, dark.depth)
    assert r.counts == dark.bed_counts
    assert r.white_gains is not None and all(1.4 < g < 1.9 for g in r.white_gains)
