"""Tuning and falsification of the sphere (``--model sphere``): the same engines over its plant
folder, its gains inside its own conditions, its worst plants reported in its own parameters and
rerun by the printed command to the last bit."""

import json

import numpy as np
import pytest

from hoopjax.cli import main

SPHERE = ["--model", "sphere"]
#: A short problem: 8 rollouts of 2 s from the go-to-point start, 20 ms steps.
SHORT = ["--T-train", "2", "--dt-train", "0.02", "--T-val", "2"]


def test_tune_keeps_the_sphere_s_gains_inside_its_conditions_and_falsify_reruns(tmp_path, capsys):
    from hoopjax.core import Gains
    from hoopjax.plants.sphere import SphereParams, conditions
    from hoopjax.plants.sphere.defaults import TUNE_INIT

    out = tmp_path / "t"
    argv = ["tune", *SPHERE, "--iters", "2", "--n-train", "8", "--n-val", "8", *SHORT, "--no-progress"]
    assert main([*argv, "--out", str(out)]) == 0
    report = json.loads((out / "gains.json").read_text())
    assert report["model"] == "sphere" and report["config"]["scenario"] == "go_to_point"
    assert tuple(report["config"]["init"]) == TUNE_INIT
    tuned = Gains(report["kp"], report["kd"], report["ki"])
    constants = conditions.default_constants(SphereParams())
    assert bool(conditions.bounds(tuned, constants).satisfied)  # every iterate is feasible
    assert report["paper_gains"]["satisfied"] is True  # the paper's gains meet the sphere's conditions
    assert report["ki_max"] == pytest.approx(float(conditions.bounds(tuned, constants).ki_max), rel=1e-5)
    assert (out / "tuning.png").stat().st_size > 10_000

    out = tmp_path / "f"
    argv = ["falsify", *SPHERE, "--starts", "2", "--iters", "1", "--T", "2", "--dt", "0.02",
            "--target", "margin", "--method", "cmaes", "--no-progress"]  # fmt: skip
    assert main([*argv, "--out", str(out)]) == 0
    worst = json.loads((out / "worst.json").read_text())
    entry = worst[0]
    assert set(entry["plant"]) == {"m_s", "I_s", "r", "m_a", "J_1", "J_2", "J_3", "l"}
    assert 0 <= entry["beta_deg"] <= 10 + 1e-4 and 0 <= entry["psi_deg"] <= 360 + 1e-3
    assert entry["plant"]["r"] == pytest.approx(0.18)  # the exact parameters stay exact
    assert entry["units"]["psi_deg"].startswith("deg") and "J_1 in kg m^2" in entry["units"]["plant"]
    assert entry["simulate"].startswith("hoopjax simulate --model sphere --scenario go_to_point")
    assert (out / "worst.png").stat().st_size > 10_000
    capsys.readouterr()
    rerun = tmp_path / "rerun.npz"
    assert main([*entry["simulate"].split()[1:], "--out", str(rerun)]) == 0
    assert float(np.load(rerun)["metric_ise"]) == entry["ise"]
    assert int(np.load(rerun)["metric_status"]) == entry["status"]


@pytest.mark.parametrize(
    "argv,message",
    [
        (["--controller", "lqi"], "the LQI's parameters are tuned on the hoop only"),
        (["--gains", "4,2,0.5"], "outside the tuning region (ki)"),  # k_I above the sphere's bound
        (["--scenario", "fixed_point"], "invalid choice: 'fixed_point'"),
    ],
)
def test_what_the_sphere_s_tuner_cannot_take_is_refused_in_one_line(tmp_path, capsys, argv, message):
    out = tmp_path / "t"
    assert main(["tune", *SPHERE, *argv, "--iters", "1", *SHORT, "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and message in err, err
    assert not out.exists() or not any(out.iterdir())


def test_the_tuning_problem_is_the_named_plant_s():
    from hoopjax.plants.sphere import SphereParams
    from tuning.config import TuneConfig
    from tuning.problem import TuningProblem

    config = TuneConfig.for_model("sphere", n_train=8, T_train=2.0, dt_train=0.02)
    problem = TuningProblem(config, model="sphere")
    assert isinstance(problem.nominal, SphereParams)
    assert problem.distribution.x0_position == (-3.0, 0.0) and problem.distribution.model == "sphere"
    line = TuningProblem(TuneConfig.for_model("sphere", scenario="straight_line"), model="sphere")
    assert line.distribution.x0_position != (-3.0, 0.0)  # each scenario's rollouts start where it starts
    with pytest.raises(ValueError, match="scenario must be one of go_to_point"):
        TuningProblem(TuneConfig(), model="sphere")  # the hoop's fixed_point is not the sphere's
    with pytest.raises(ValueError, match="the sphere's nominal model is a SphereParams"):
        TuningProblem(config, nominal=TuningProblem().nominal, model="sphere")
    with pytest.raises(ValueError, match="unknown model 'ball'"):
        TuningProblem(config, model="ball")
    from hoopjax.plants.hoop import distributions as hoop_distributions

    with pytest.raises(ValueError, match="the box is the hoop's, and the problem the sphere's"):
        TuningProblem(config, box=hoop_distributions.box(), model="sphere")
    with pytest.raises(ValueError, match="box must be a distribution"):
        TuningProblem(config, box=object(), model="sphere")
