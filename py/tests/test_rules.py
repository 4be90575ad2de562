"""Every rule of the request layer gives the same one-line message from both front ends: the
``fruitcount`` command line (its ``error:`` line, exit code 2) and the Python function (its
``ValueError``). The binary is the one ``cargo test`` built (``FRUITCOUNT_BIN`` names another)."""

import os
import subprocess
from pathlib import Path

import numpy as np
import pytest

import fruitcount

REPO = Path(__file__).resolve().parents[2]
BIN = Path(os.environ.get("FRUITCOUNT_BIN", REPO / "target" / "debug" / "fruitcount"))


def cli_error(args):
    assert BIN.is_file(), f"{BIN} is missing: run `cargo build -p fruitcount-cli` (scripts/test does)"
    out = subprocess.run([str(BIN), *args], capture_output=True, text=True, timeout=120)
    assert out.returncode == 2, (args, out.returncode, out.stderr)
    lines = out.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: "), out.stderr
    return lines[0][len("error: "):]


def py_error(call):
    with pytest.raises(ValueError) as e:
        call()
    return str(e.value)


RGB = np.zeros((4, 4, 3), np.uint8)

RULES = {
    "a scenario or a seed": (
        ["render", "--bed", "3", "--side", "west", "--scenario", "eval_1", "--seed", "2", "--rgb", "x.png"],
        lambda: fruitcount.render_bed(3, "west", scenario="eval_1", seed=2),
    ),
    "procedural plants need a seed": (
        ["render", "--bed", "3", "--side", "west", "--procedural", "--rgb", "x.png"],
        lambda: fruitcount.render_bed(3, "west", procedural=True),
    ),
    "a bed that does not exist": (
        ["render", "--bed", "28", "--side", "west", "--rgb", "x.png"],
        lambda: fruitcount.render_bed(28, "west"),
    ),
    "an aisle side that does not exist": (
        ["render", "--bed", "3", "--side", "north", "--rgb", "x.png"],
        lambda: fruitcount.render_bed(3, "north"),
    ),
    "a scenario's plants are its own": (
        ["mission", "--scenario", "eval_4", "--procedural"],
        lambda: fruitcount.run_mission(scenario="eval_4", procedural=True),
    ),
    "no mission": (["mission"], lambda: fruitcount.run_mission()),
    "a mission that does not parse": (
        ["mission", "Apple", "1", "2"],
        lambda: fruitcount.run_mission("Apple 1 2"),
    ),
    "negative wind": (
        ["mission", "Tomato", "2", "--wind", "-1"],
        lambda: fruitcount.run_mission("Tomato 2", wind_n=-1.0),
    ),
    "non-finite odometry noise": (
        ["mission", "Tomato", "2", "--odometry-noise", "nan"],
        lambda: fruitcount.run_mission("Tomato 2", odometry_noise_m=float("nan")),
    ),
    "an unknown strategy": (
        ["mission", "Tomato", "2", "--strategy", "fast"],
        lambda: fruitcount.run_mission("Tomato 2", strategy="fast"),
    ),
    "no mission to evaluate": (["eval", "--missions", "0"], lambda: fruitcount.evaluate(0)),
    "no thread": (
        ["eval", "--missions", "1", "--jobs", "0"],
        lambda: fruitcount.evaluate(1, jobs=0),
    ),
    "an unknown fruit to replay": (
        ["replay", "none.mcap", "--fruit", "apple"],
        lambda: fruitcount.replay("none.mcap", fruit="apple"),
    ),
    "a negative pair tolerance": (
        ["replay", "none.mcap", "--pair-tolerance=-1"],
        lambda: fruitcount.replay("none.mcap", pair_tolerance_s=-1.0),
    ),
    "an unknown fruit to count": (
        ["count", "--rgb", "none.png", "--fruit", "banana"],
        lambda: fruitcount.count_fruits(RGB, fruit="banana"),
    ),
}


@pytest.mark.parametrize("rule", list(RULES))
def test_both_front_ends_give_the_same_message(rule, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    args, call = RULES[rule]
    assert cli_error(args) == py_error(call)
