"""Failure probabilities and falsification on the margin: the estimators against known answers
and against each other, chunk invariance, the no-failure case, the command line and its bad input."""

import json

import numpy as np
import pytest
import scipy.stats

import hoopjax as hj
from hoopjax.cli import main
from hoopjax.sweeps import box, clopper_pearson, cross_entropy, failure_probability, monte_carlo, sweep

#: The cheap problem: the paper's gains on the +-20 %, 30-degree box for 1 s, where 1.5 % of the
#: rollouts fail (the falsify test's problem).
CHEAP = {"T": 1.0, "dt": 0.01}
CHEAP_BOX = box(0.2, 30.0)


@pytest.mark.parametrize("k, n", [(0, 10), (3, 100), (8, 393216), (18, 1048576), (100, 1000), (1000, 1000)])
def test_clopper_pearson_equals_the_beta_quantiles(k, n):
    lo, hi = clopper_pearson(k, n)
    expected_lo = scipy.stats.beta.ppf(0.025, k, n - k + 1) if k > 0 else 0.0
    expected_hi = scipy.stats.beta.ppf(0.975, k + 1, n - k) if k < n else 1.0
    assert lo == pytest.approx(expected_lo, rel=1e-8, abs=1e-15)
    assert hi == pytest.approx(expected_hi, rel=1e-8)
    with pytest.raises(ValueError, match="0 <= k <= n"):
        clopper_pearson(5, 4)


# Known answers, p = 1e-4 each, in the 5-D cube: a half-space in one coordinate (the optimal
# proposal is narrow in it), a slab-corner (the hoop's failure set's shape), and two opposite
# slabs (two modes: the proposal stays broad).
KNOWN = {
    "half-space": lambda z: z[:, 0] - (1 - 1e-4),
    "slab corner": lambda z: np.minimum(np.minimum(0.02 - z[:, 4], z[:, 3] - 0.9), z[:, 2] - 0.95),
    "two slabs": lambda z: np.maximum(z[:, 0] - (1 - 5e-5), 5e-5 - z[:, 0]),
}


@pytest.mark.parametrize("name", sorted(KNOWN))
def test_cross_entropy_is_unbiased_with_honest_intervals_on_known_answers(name):
    """Over 6 seeds the estimates scatter about 1e-4 as their standard errors say, and at least 5
    of the 6 intervals hold it; where the proposal still covers the cube, the weights' mean is 1
    within its standard error (it is 1 in expectation whatever the proposal: a wrong weight would
    move it)."""
    estimates = [cross_entropy(KNOWN[name], 5, seed=seed)[0] for seed in range(6)]
    values = np.array([e.estimate for e in estimates])
    errors = np.array([e.details["std_error"] for e in estimates])
    assert np.all(np.abs(values - 1e-4) < 4 * errors) and np.all(errors < 0.1 * 1e-4)
    assert sum(e.ci95[0] <= 1e-4 <= e.ci95[1] for e in estimates) >= 5
    assert all(e.rollouts <= 2000 * 12 + 20000 for e in estimates)
    if name == "two slabs":  # the proposal still covers the cube: the weights integrate to 1
        for e in estimates:
            assert abs(e.details["weight_mean"] - 1) < 4 * e.details["weight_mean_std_error"]


def test_cross_entropy_refuses_settings_that_cannot_work():
    for kwargs, message in (
        ({"samples": 100}, "samples per level must be an integer from 240 to 2"),
        ({"samples": 2**31}, "samples per level must be an integer from 240 to 2"),
        ({"final": 9}, "final samples must be an integer from 10 to 2"),
        ({"elite": 0.7}, "elite fraction must be in"),
        ({"levels": 0}, "levels must be an integer from 1 to 2"),
    ):
        with pytest.raises(ValueError, match=message):
            cross_entropy(KNOWN["half-space"], 5, **kwargs)


@pytest.mark.optimized  # 80,000 rollouts of 1,000 steps: unoptimized they ran 3.5x as long
def test_failure_probability_agrees_between_methods_and_for_any_chunking():
    """Monte Carlo (the box's own draw, as ``hoopjax sweep`` runs it) and cross-entropy importance
    sampling agree where failures are rare and two-moded (about 4.5e-3, at either end of the
    incline range: the mixture proposal finds both); the estimate is the same to the last bit for
    another chunking of its sweeps; the design point fails."""
    rare_box, horizon = box(0.3, 10.0), {"T": 10.0, "dt": 0.01}
    settings = {"cross_entropy_final": 8192, "seed": 3, **horizon}
    both = failure_probability(rare_box, monte_carlo_rollouts=16384, **settings)
    mc, ce = both["estimates"]
    assert mc.method == "monte_carlo" and ce.method == "cross_entropy"
    plain = sweep(rare_box, n=16384, seed=3, progress=False, **horizon)
    assert mc.failures == int((plain.metrics["status"] != 0).sum()) and mc.rollouts == 16384
    assert mc.ci95 == clopper_pearson(mc.failures, 16384) and 30 < mc.failures < 130
    # The two estimates agree within their combined standard errors; the importance sampler's
    # is the sharper one.
    mc_error = np.sqrt(mc.estimate * (1 - mc.estimate) / 16384)
    assert abs(ce.estimate - mc.estimate) < 3 * np.hypot(mc_error, ce.details["std_error"])
    assert ce.details["std_error"] < mc_error
    # Both pieces of the failure set, one at each end of the incline range, are in the proposal.
    beta_of_means = both["proposal"].cube_means()[:, -1]
    assert ce.details["reached_failure"] and beta_of_means.min() < 0.2 and beta_of_means.max() > 0.8
    # Chunks of 2048: the levels' program again, and the final draw in four chunks.
    rechunked = failure_probability(rare_box, monte_carlo_rollouts=None, chunk=2048, **settings)
    assert rechunked["estimates"][0].estimate == ce.estimate
    np.testing.assert_array_equal(rechunked["design_point"], both["design_point"])
    assert ce.details["design_margin"] > 0


def test_a_box_where_nothing_fails_gives_a_bound_and_no_estimate():
    """Monte Carlo without a failure bounds P(fail) by its interval's upper end; the cross-entropy
    levels reach no failure and give no estimate (and no design point)."""
    mc = monte_carlo(np.zeros(2048, bool))
    assert mc.failures == 0 and mc.ci95 == (0.0, pytest.approx(1 - 0.025 ** (1 / 2048)))
    assert "no failure in 2048 rollouts" in mc.details["note"]
    safe = box(0.05, 2.0)
    result = failure_probability(
        safe, monte_carlo_rollouts=None, cross_entropy_samples=256, cross_entropy_final=256, levels=2,
        T=2.0, dt=0.01,
    )  # fmt: skip
    (ce,) = result["estimates"]
    assert ce.ci95 is None and ce.estimate is None and ce.failures == 0 and not ce.details["reached_failure"]
    assert result["design_point"] is None


def test_bad_probability_and_point_input_is_refused():
    grid = hj.sweeps.Grid(factors={"m_a": (1.0, 1.1)})
    for call, message in (
        (lambda: failure_probability(grid, **CHEAP), "needs a box with unit-cube coordinates"),
        (lambda: failure_probability(box(0.0, 0.0), **CHEAP), "the box has no volume"),
        (lambda: failure_probability(CHEAP_BOX, monte_carlo_rollouts=None, cross_entropy_samples=None),
         "at least one method"),
        (lambda: failure_probability(CHEAP_BOX, monte_carlo_rollouts=0), "positive integer"),
        (lambda: sweep(CHEAP_BOX, points=np.full((2, 5), 1.5), **CHEAP), "inside the unit cube"),
        (lambda: sweep(CHEAP_BOX, points=np.zeros((2, 4)), **CHEAP), r"shape \(n, 5\)"),
        (lambda: sweep(CHEAP_BOX, n=3, points=np.zeros((2, 5)), **CHEAP), "one point per rollout"),
        (lambda: sweep(grid, points=np.zeros((2, 1)), **CHEAP), "points need a distribution"),
        (lambda: monte_carlo([]), "at least one rollout"),
    ):  # fmt: skip
        with pytest.raises(ValueError, match=message):
            call()


def test_falsify_finds_failures_on_the_margin_and_estimates_their_probability(tmp_path, capsys):
    """CMA-ES on the margin over the cheap box finds failing plants, each of which fails when its
    printed command reruns it; --probability records both estimates, the design point and the
    figure; bad input is refused in one line with nothing written."""
    out = tmp_path / "f"
    argv = ["falsify", "--starts", "8", "--iters", "2", "--method", "cmaes", "--spread", "0.2",
            "--beta-deg", "30", "--T", "10", "--dt", "0.01", "--no-progress"]  # fmt: skip
    # Monte Carlo, the levels and the final draw all of 256 rollouts: one program each way.
    probability = ["--probability", "--mc-rollouts", "256", "--ce-samples", "256", "--ce-final", "256"]
    assert main([*argv, *probability, "--out", str(out)]) == 0
    report = json.loads((out / "falsify.json").read_text())
    assert report["target"] == "margin" and set(report["methods"]) == {"cmaes", "random"}
    assert report["failure_found"] and report["methods"]["cmaes"]["rollouts"] == 8 * (2 * 6 + 1)
    for entry in report["failures"]:
        assert entry["status"] != 0 and entry["margin"] > 0 and entry["value"] > 0
    rerun = tmp_path / "rerun.npz"
    assert main([*report["failures"][0]["simulate"].split()[1:], "--out", str(rerun)]) == 0
    assert int(np.load(rerun)["metric_status"]) == report["failures"][0]["status"]
    methods = [e["method"] for e in report["failure_probability"]]
    assert methods == ["monte_carlo", "cross_entropy"]
    for e in report["failure_probability"]:
        assert e["ci95"][0] <= e["estimate"] <= e["ci95"][1] and e["rollouts"] > 0
    assert report["design_point"]["margin"] > 0 and report["design_point"]["method"] == "cross_entropy"
    assert (out / "probability.png").stat().st_size > 10_000 and (out / "worst.png").stat().st_size > 10_000
    printed = capsys.readouterr().out
    assert "CMA-ES: failure found" in printed and "P(fail), cross entropy" in printed
    for bad, message in (
        (["--method", "newton"], "methods must be distinct names among gradient, cmaes"),
        (["--method", "cmaes", "--starts", "1"], "CMA-ES needs a population (starts) of at least 2"),
        (["--spread", "0", "--beta-deg", "0"], "the box has no volume"),
        (["--probability", "--mc-rollouts", "0", "--ce-samples", "0"], "--probability needs a method"),
        (["--probability", "--ce-samples", "10"], "samples per level must be an integer from 240"),
        (["--ce-final", "100"], "--ce-final sets the failure probability: add --probability"),
        (["--window", "5"], "window must be 0 (the exact gradient) or in [dt, T)"),
        (["--window", "0.1", "--method", "cmaes"], "window applies to the gradient search"),
    ):
        target = tmp_path / "bad"
        assert main(["falsify", "--T", "1", "--dt", "0.01", *bad, "--out", str(target)]) == 2
        err = capsys.readouterr().err
        assert message in err and len(err.strip().splitlines()) == 1, err
        assert not target.exists()
