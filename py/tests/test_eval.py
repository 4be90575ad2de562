"""The evaluation from Python: summary and records, determinism, bad inputs."""

import pytest

import fruitcount


def test_evaluate_returns_the_summary_and_every_record():
    # Seed 0's first two missions, flown on two threads.
    r = fruitcount.evaluate(2, seed=0, jobs=2)
    s, recs = r["summary"], r["records"]
    assert s["missions"] == 2 and len(recs) == 2
    assert [x["index"] for x in recs] == [0, 1]
    assert all(x["eval_seed"] == 0 and x["strategy"] == "default" for x in recs)
    mean_total = sum(x["points"]["total"] for x in recs) / 2
    assert s["mean"]["total"] == pytest.approx(mean_total)
    assert s["counting_errors"]["missions"] == sum(x["count"] != x["truth"] for x in recs)
    assert s["voided"]["share"] == 0.0
    # Mission i of a seed is always the same mission, whatever the thread count.
    again = fruitcount.evaluate(1, seed=0, jobs=1)
    assert again["records"][0] == recs[0]


def test_bad_arguments():
    with pytest.raises(ValueError, match="the number of missions must be at least 1"):
        fruitcount.evaluate(0)
    with pytest.raises(ValueError, match="unknown strategy `fast`"):
        fruitcount.evaluate(1, strategy="fast")
    with pytest.raises(ValueError, match="the number of threads must be at least 1"):
        fruitcount.evaluate(1, jobs=0)
