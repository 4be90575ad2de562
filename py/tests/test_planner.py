"""The planner from Python: tours, time parametrisation, whole missions, bad inputs."""

import itertools
import math
from pathlib import Path

import numpy as np
import pytest

import fruitcount


def brute_force(c):
    n = len(c)
    best = math.inf
    for perm in itertools.permutations(range(1, n)):
        order = (0, *perm)
        best = min(best, sum(c[order[i]][order[(i + 1) % n]] for i in range(n)))
    return best


def test_solve_tsp_matches_brute_force():
    rng = np.random.default_rng(3)
    for n in range(3, 9):
        pts = rng.uniform(0, 20, (n, 2))
        c = np.linalg.norm(pts[:, None] - pts[None], axis=-1)
        order, cost = fruitcount.solve_tsp(c)
        assert sorted(order) == list(range(n)) and order[0] == 0
        assert cost == pytest.approx(brute_force(c.tolist()))
        # Integer matrices work too (the fast_tsp convention).
        order_i, cost_i = fruitcount.solve_tsp((c * 1000).astype(np.int64))
        assert sorted(order_i) == list(range(n))


def test_parametrize_straight_line_is_bang_bang():
    wp = np.array([[0.0, 0.0, 2.0, 0.0], [5.0, 0.0, 2.0, 0.0], [10.0, 0.0, 2.0, 0.0]])
    r = fruitcount.parametrize_path(wp, [5, 5, 5, 2.5], [1.5, 1.5, 1.0, 1.5])
    assert r["duration_s"] == pytest.approx(2 * math.sqrt(10 / 1.5), rel=0.005)
    acc = np.array(r["acceleration"])
    assert np.max(np.abs(acc[:, 0])) <= 1.5 * 1.01


def test_plan_mission_report():
    p = fruitcount.plan_mission("Tomato", [2, 3, 8])
    assert p["plant"] == "Tomato" and p["beds"] == [2, 3, 8]
    assert len(p["order"]) == 6 and len(p["costs"]) == 7
    assert p["duration_s"] == pytest.approx(p["trajectory"][-1]["t"])
    b = p["bound"]["views"]
    assert b["distance_m"] <= p["length_m"] and b["time_s"] <= p["duration_s"]
    assert "uncovered" not in p


def test_plan_mission_for_a_camera_names_the_faces_no_pose_covers():
    ideal = fruitcount.plan_mission("Tomato", [1, 19], camera="ideal")
    assert ideal["order"] == fruitcount.plan_mission("Tomato", [1, 19])["order"]
    d435 = fruitcount.plan_mission("Tomato", [1, 19], camera="realsense_d435")
    assert [u["face"] for u in d435["uncovered"]] == ["bed 1 west", "bed 19 east"]
    assert all("cuts off" in u["why"] for u in d435["uncovered"])
    assert d435["viewpoints"] != ideal["viewpoints"]
    # The same camera as its file: the same plan.
    path = Path(__file__).resolve().parents[2] / "data" / "cameras" / "realsense_d435.toml"
    assert fruitcount.plan_mission("Tomato", [1, 19], camera=path)["viewpoints"] == d435["viewpoints"]
    with pytest.raises(ValueError, match="fisheye"):
        fruitcount.plan_mission("Tomato", [1], camera="fisheye")
    with pytest.raises(TypeError, match="camera: expected"):
        fruitcount.plan_mission("Tomato", [1], camera=3)


def test_planner_bad_inputs():
    with pytest.raises(ValueError, match="square"):
        fruitcount.solve_tsp(np.zeros((3, 4)))
    with pytest.raises(ValueError, match="cost 0 → 1 is -1"):
        fruitcount.solve_tsp(-np.ones((2, 2)))
    with pytest.raises(TypeError, match="costs: expected a numpy.ndarray"):
        fruitcount.solve_tsp([[0, 1], [1, 0]])
    with pytest.raises(ValueError, match="positive"):
        fruitcount.parametrize_path(np.array([[0.0, 0.0], [1.0, 0.0]]), [0.0, 1.0], [1.0, 1.0])
    with pytest.raises(ValueError, match="listed twice"):
        fruitcount.plan_mission("Tomato", [2, 2])
    with pytest.raises(ValueError, match="Tomato, Pepper or Eggplant"):
        fruitcount.plan_mission("Banana", [2])
