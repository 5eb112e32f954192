"""Gain tuning: feasibility by construction, resume, the command line, fronts, worst-case search
and min-max tuning (gradients: test_gradients.py)."""

import dataclasses
import json
import os
import re
import subprocess
import sys

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import hoopjax as hj
from hoopjax.cli import main
from hoopjax.conditions import bounds, default_constants
from tuning.feasible import FeasibleGains
from tuning.optimize import TuneConfig, tune

CONSTANTS = default_constants(hj.pendulum())
PARAM = FeasibleGains(CONSTANTS)
to_gains = jax.jit(PARAM.__call__)


@settings(max_examples=300, deadline=None)
@given(st.lists(st.floats(-30, 30), min_size=3, max_size=3))
def test_every_unconstrained_point_maps_to_feasible_gains(u):
    g = to_gains(jnp.asarray(u, jnp.float64))
    b = bounds(g, CONSTANTS)
    assert bool(b.satisfied)
    # with the margin: strictly inside, not on the boundary
    assert float(g.ki) <= (1 - PARAM.margin) * float(b.ki_max) * (1 + 1e-9)
    assert float(g.kp) >= (1 + PARAM.margin) * float(b.kp_min) * (1 - 1e-9)


def test_inverse_round_trip_and_outside_points():
    for gains in (hj.Gains(4.0, 2.0, 0.5), hj.Gains(16.0, 7.0, 4.0)):
        back = PARAM(PARAM.inverse(gains))
        np.testing.assert_allclose(
            [float(back.kp), float(back.kd), float(back.ki)], [gains.kp, gains.kd, gains.ki], rtol=1e-9
        )
    with pytest.raises(ValueError, match="outside the tuning region"):
        PARAM.inverse(hj.Gains(10.0, 7.0, 4.0))  # kp below the (kpCond) bound


#: A run long enough to be killed part way.
LONG_RUN = dict(iters=1000, n_train=8, n_val=16, T_train=1.0, dt_train=0.01, T_val=1.0, validate_every=1000,
                patience=0)  # fmt: skip
TINY = dict(
    iters=4, n_train=4, n_val=64, T_train=1.0, dt_train=0.01, T_val=2.0, validate_every=2, checkpoint_every=1
)


def test_patience_stops_a_run_and_resume_checks_its_settings(tmp_path):
    """(Resuming an interrupted run: test_a_run_killed_on_two_devices_resumes_to_the_same_iterates.)"""
    # Patience: with none to spare, the run stops one iteration after its best and says so;
    # resuming that stopped run does nothing more. (The kill test's program: compiled once.)
    eager = TuneConfig(**{**LONG_RUN, "patience": 1, "resample_every": 1})  # a new batch each step
    stopped = tune(eager, out_dir=tmp_path / "stop", progress=False)
    best = stopped.report["best_iteration"]
    assert stopped.report["stopped_early"] and len(stopped.history) == best + 2
    assert stopped.report["stop_reason"] == (
        f"stopped early at iteration {best + 2} (patience 1); best iteration {best}"
    )
    again = tune(eager, out_dir=tmp_path / "stop", resume=True, progress=False)
    assert len(again.history) == len(stopped.history)
    # A stopped or finished run can be extended: more patience (the same program), or more
    # iterations (the cosine schedule's length is compiled in: one more compile). Fewer
    # iterations than done are refused.
    more = TuneConfig(**{**eager.__dict__, "patience": 3})
    extended = tune(more, out_dir=tmp_path / "stop", resume=True, progress=False, stop_after=2)
    assert len(extended.history) == len(stopped.history) + 2
    assert extended.history[: len(stopped.history)] == stopped.history
    with pytest.raises(ValueError, match="give --iters above it to extend the run"):
        tune(
            TuneConfig(**{**more.__dict__, "iters": 2}),
            out_dir=tmp_path / "stop",
            resume=True,
            progress=False,
        )
    with pytest.raises(ValueError, match=r"made for another configuration \(seed differ"):
        tune(
            TuneConfig(**{**eager.__dict__, "seed": 1}),
            out_dir=tmp_path / "stop",
            resume=True,
            progress=False,
        )


def test_a_damaged_checkpoint_is_one_line_before_any_work(tmp_path, capsys):
    """Truncated, empty, garbage, a directory, missing or misshapen arrays, non-finite values, another
    problem: each is named in one line, before anything compiles."""
    from tuning import best as best_iterate
    from tuning.optimize import _save_checkpoint, make_optimizer

    config = TuneConfig(**TINY)
    u = PARAM.inverse(hj.Gains(*config.init))
    state = make_optimizer(config).init(u)
    good = tmp_path / "good" / "checkpoint.npz"
    good.parent.mkdir()
    _save_checkpoint(good, config, u, state, 0, [], best_iterate.init(u), {})
    arrays = dict(np.load(good))

    def variant(name, **changes):
        path = tmp_path / name / "checkpoint.npz"
        path.parent.mkdir()
        np.savez(path, **{k: v for k, v in {**arrays, **changes}.items() if v is not None})
        return path.parent

    cases = {
        "truncated": (
            "not an npz archive, or truncated",
            lambda d: d.joinpath("checkpoint.npz").write_bytes(good.read_bytes()[:200]),
        ),
        "empty": ("the file is empty", lambda d: d.joinpath("checkpoint.npz").write_bytes(b"")),
        "garbage": (
            "not an npz archive",
            lambda d: d.joinpath("checkpoint.npz").write_bytes(b"\x00garbage" * 50),
        ),
        "directory": ("it is a directory", lambda d: d.joinpath("checkpoint.npz").mkdir()),
    }
    dirs = {}
    for name, (message, make) in cases.items():
        (tmp_path / name).mkdir()
        make(tmp_path / name)
        dirs[name] = (tmp_path / name, message)
    dirs["missing"] = (variant("missing", best_u=None), "missing best_u")
    dirs["shape"] = (variant("shape", u=np.zeros(5)), "u has shape (5,)")
    dirs["nan"] = (variant("nan", u=np.full(3, np.nan)), "u is not finite")
    dirs["json"] = (variant("json", history=np.asarray("{not json")), "is not JSON")
    dirs["other"] = (
        variant("other", problem=np.asarray(json.dumps({"hardware": 1}))),
        "made for another configuration",
    )
    dirs["count"] = (
        variant("count", iteration=np.asarray(3)),
        "iteration 3 does not match its history of 0 rows",
    )
    for name, (directory, message) in dirs.items():
        with pytest.raises(ValueError, match=re.escape(message)) as err:
            tune(config, out_dir=directory, resume=True, progress=False)
        assert f"checkpoint {directory / 'checkpoint.npz'}" in str(err.value), name
        assert "allow_pickle" not in str(err.value), name
    # From the command line: one line, exit status 2, the checkpoint kept as it was.
    before = (tmp_path / "truncated" / "checkpoint.npz").read_bytes()
    argv = [
        "tune",
        "--iters",
        "4",
        "--n-train",
        "4",
        "--resume",
        "--no-progress",
        "--out",
        str(tmp_path / "truncated"),
    ]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "is corrupt (not an npz archive, or truncated)" in err, err
    assert (tmp_path / "truncated" / "checkpoint.npz").read_bytes() == before


def test_tune_cli_writes_outputs(tmp_path, capsys):
    """The command line on the kill test's problem (one compiled program for the three tests),
    with the problem flags that change only the batch."""
    argv = [
        "tune",
        "--iters",
        "1000",
        "--n-train",
        "8",
        "--n-val",
        "16",
        "--T-train",
        "1",
        "--dt-train",
        "0.01",
    ]
    argv += ["--T-val", "1", "--validate-every", "1000", "--spread", "0.2", "--beta-deg", "10"]
    argv += ["--patience", "1", "--resample-every", "1", "--no-progress"]
    assert main([*argv, "--out", str(tmp_path)]) == 0
    gains = json.loads((tmp_path / "gains.json").read_text())
    assert gains["problem"]["hardware"]["control_rate_hz"] is None and gains["config"]["spread"] == 0.2
    for key in ("kp", "kd", "ki", "constants", "satisfied", "val_success_rate", "val_mean_capped_ise"):
        assert key in gains
    best = gains["best_iteration"]
    assert gains["satisfied"] is True and gains["stop_reason"] == (
        f"stopped early at iteration {best + 2} (patience 1); best iteration {best}"
    )
    paper, diff = gains["paper_gains"], gains["tuned_minus_paper"]
    assert paper["val_mean_capped_ise_se"] > 0 and paper["val_success_rate_se"] >= 0
    assert paper["satisfied"] is True  # the paper's gains on the paper's robot
    worse = (diff["mean_capped_ise"] > 2 * diff["mean_capped_ise_se"]
             or diff["success_rate"] < -2 * diff["success_rate_se"])  # fmt: skip
    assert (gains["next_step"] is not None) == worse
    assert diff["mean_capped_ise"] == pytest.approx(
        gains["val_mean_capped_ise"] - paper["val_mean_capped_ise"]
    )
    history = json.loads((tmp_path / "history.json").read_text())
    assert len(history) == best + 2 and {"loss", "kp", "grad_norm", "wall_time_s"} <= set(history[0])
    assert (tmp_path / "tuning.png").stat().st_size > 10_000
    out = capsys.readouterr().out
    assert "tuned - paper on the same 16 rollouts" in out and "stopped early at iteration" in out
    assert ("next step:" in out) == worse
    assert (
        main(["tune", "--init", "10,7,4", "--iters", "1", "--no-progress", "--out", str(tmp_path / "x")]) == 2
    )
    assert "outside the tuning region" in capsys.readouterr().err
    assert main(["tune", "--resume", "--no-progress", "--out", str(tmp_path / "none")]) == 2
    capsys.readouterr()
    assert main([*argv, "--out", str(tmp_path)]) == 2  # a finished run is kept
    assert "holds a tuning run" in capsys.readouterr().err
    for changed in (["--torque-limit", "20"], ["--scenario", "sinusoidal"], ["--spread", "0.3"]):
        assert main([*argv, *changed, "--resume", "--out", str(tmp_path)]) == 2
        assert "made for another configuration" in capsys.readouterr().err, changed


def test_a_run_killed_on_two_devices_resumes_to_the_same_iterates(tmp_path):
    """SIGKILL a two-device run once it has checkpointed, resume it here on one device: the
    iterates are those of a run that was never interrupted (the batch split changes only rounding)."""
    import signal
    import time

    killed = tmp_path / "killed"
    flags = ["--iters", "1000", "--n-train", "8", "--n-val", "16", "--T-train", "1", "--dt-train", "0.01"]
    flags += ["--T-val", "1", "--validate-every", "1000", "--patience", "0", "--no-progress"]
    proc = subprocess.Popen(
        [sys.executable, "-m", "hoopjax", "tune", *flags, "--cpu-devices", "2", "--out", str(killed)],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
    )
    checkpoint, done, deadline = killed / "checkpoint.npz", 0, time.monotonic() + 180
    try:
        while done < 5 and proc.poll() is None and time.monotonic() < deadline:
            time.sleep(0.02)
            if checkpoint.exists():
                done = int(np.load(checkpoint)["iteration"])
        proc.send_signal(signal.SIGKILL)
    finally:
        proc.wait()
    assert proc.returncode == -signal.SIGKILL and done >= 5, proc.stderr.read().decode()
    saved = np.load(checkpoint)
    done = int(saved["iteration"])
    problem = json.loads(str(saved["problem"]))
    config = TuneConfig(**LONG_RUN)
    resumed = tune(config, out_dir=killed, resume=True, stop_after=3, description=problem, progress=False)
    fresh = tune(config, out_dir=tmp_path / "fresh", stop_after=done + 3, description=problem, progress=False)
    assert len(resumed.history) == done + 3
    np.testing.assert_allclose(
        [h["loss"] for h in resumed.history], [h["loss"] for h in fresh.history], rtol=1e-5
    )
    for key in ("kp", "kd", "ki"):
        assert float(getattr(resumed.gains, key)) == pytest.approx(float(getattr(fresh.gains, key)), rel=1e-5)


def test_derivative_free_baselines_minimize_a_quadratic():
    from tuning.search import cma_es, random_search

    target = np.array([1.0, -2.0, 0.5])
    f = lambda u: float(np.sum((np.asarray(u) - target) ** 2))  # noqa: E731
    *_, (n, best_u, best) = random_search(f, np.zeros(3), evaluations=400, scale=2.0, report_every=100)
    assert n == 400 and best < f(np.zeros(3)) * 0.2 and best == pytest.approx(f(best_u))
    pytest.importorskip("cma")
    *_, (n, best_u, best) = cma_es(f, np.zeros(3), evaluations=400)
    assert n >= 400 - 8 and best < 1e-6 and np.allclose(best_u, target, atol=1e-3)


def test_feasible_gains_compare_every_field_and_configs_reject_bad_values():
    c = default_constants(hj.pendulum())
    assert FeasibleGains(c) == FeasibleGains(c) and hash(FeasibleGains(c)) == hash(FeasibleGains(c))
    assert FeasibleGains(c) != FeasibleGains(c, smoothing=0.05)  # a different map, a different cache key
    assert hash(FeasibleGains(c)) != hash(FeasibleGains(c, smoothing=0.05))
    for bad, message in (
        ({"tail_weight": float("nan")}, "tail_weight must be non-negative and finite"),
        ({"init": (4.0, 2.0)}, "three positive finite gains"),
        ({"n_train": 2**31}, "n_train must be a positive integer below 2"),
        ({"scenario": "circle"}, "scenario must be one of"),
        ({"spread": 1.0}, "spread must be in"),
        ({"init": (4.0, 2.0, float("inf"))}, "three positive finite gains"),
        ({"controller": "mpc"}, "controller must be one of pid, lqi"),
        # once XLA's out-of-memory message after an empty folder was made
        ({"n_train": 100_000_000}, "needs about 762.9 GiB"),
        ({"grad": "reverse", "gradient": "clipped", "n_train": 1_000_000}, "train on fewer rollouts"),
    ):
        if "GiB" in message and os.sysconf("SC_PHYS_PAGES") * os.sysconf("SC_PAGE_SIZE") > 2**40:
            continue  # a machine with over a TiB would take it
        with pytest.raises(ValueError, match=message):
            TuneConfig(**bad).validate()


def test_falsify_finds_a_worse_plant_than_its_start_and_the_report_reproduces(tmp_path, capsys):
    """Gradient ascent of the cost from 2 starts; the worst plant, rerun with the reported
    simulate flags, gives the reported ISE to the last bit."""
    out = tmp_path / "f"
    # The long-run problem's horizon and step: the adversarial test reuses these programs.
    argv = ["falsify", "--starts", "2", "--iters", "3", "--T", "1", "--dt", "0.01", "--spread", "0.2",
            "--target", "cost", "--method", "gradient"]  # fmt: skip
    assert main([*argv, "--beta-deg", "30", "--no-progress", "--out", str(out)]) == 0
    worst = json.loads((out / "worst.json").read_text())
    report = json.loads((out / "falsify.json").read_text())
    assert [w["value"] for w in worst] == sorted((w["value"] for w in worst), reverse=True) and len(
        worst
    ) == 2
    assert set(report["methods"]) == {"gradient", "random"} and report["target"] == "cost"
    assert report["budget_rollouts"] == 2 * (3 * 6 + 1) and report["random_sampling"]["rollouts"] == 38
    for entry in worst:
        p = entry["plant"]
        assert 0.8 * 1.0 - 1e-6 <= p["m_h"] <= 1.2 * 1.0 + 1e-6 and abs(entry["beta_deg"]) <= 30 + 1e-4
        assert p["r"] == pytest.approx(0.18) and p["l"] == pytest.approx(0.14)  # exact parameters stay exact
    assert (out / "worst.png").stat().st_size > 10_000
    assert "rerun: hoopjax simulate" in capsys.readouterr().out
    rerun = tmp_path / "rerun.npz"
    simulate_args = worst[0]["simulate"].split()[1:]
    assert main([*simulate_args, "--out", str(rerun)]) == 0
    assert float(np.load(rerun)["metric_ise"]) == worst[0]["ise"]
    assert int(np.load(rerun)["metric_status"]) == worst[0]["status"]
    # The search climbs from its random starts, and reports the best it saw.
    progress = [v for _, v in report["methods"]["gradient"]["progress"]]
    assert len(progress) == 4 and progress[-1] > progress[0] and worst[0]["value"] >= max(progress) - 1e-3
    from tuning.falsify import falsify

    config = TuneConfig(T_train=1.0, dt_train=0.01, spread=0.2, beta_deg=30.0)
    for bad, message in (
        ({"starts": 0}, "starts must be an integer from 1 to 100000"),
        ({"step": -1.0}, "step must be"),
        ({"target": "ise"}, "target must be one of margin, cost"),
        ({"methods": ("gradient", "gradient")}, "methods must be distinct names"),
        ({"methods": ("cmaes",), "starts": 1}, "CMA-ES needs a population"),
        ({"window": 2.0}, "window must be 0"),
    ):
        with pytest.raises(ValueError, match=message):
            falsify(hj.Gains(), config, **bad)
    with pytest.raises(ValueError, match="the box has no volume"):
        falsify(hj.Gains(), dataclasses.replace(config, spread=0.0, beta_deg=0.0))


def test_a_front_of_weightings_runs_as_one_batched_program(tmp_path, capsys):
    """Two weightings at once: the point with the run's own weights reproduces the single run (the
    vmapped step is the plain step per point); the weights span the range; the CLI writes the front.
    (The patience test's problem: the single run's program is already compiled.)"""
    from tuning.front import front_factors, tune_front

    config = TuneConfig(**{**LONG_RUN, "patience": 1, "resample_every": 1})
    front = tune_front(config, 2, progress=False, low=1.0, high=10.0)
    np.testing.assert_allclose(front_factors(2), [0.1, 10.0])
    same, heavy = front.points
    assert same["weights"]["tail_weight"] == pytest.approx(1.0) and heavy["weights"][
        "failure_weight"
    ] == pytest.approx(200.0)
    alone = tune(config, progress=False)
    single = [float(getattr(alone.gains, k)) for k in ("kp", "kd", "ki")]
    np.testing.assert_allclose([same["kp"], same["kd"], same["ki"]], single, rtol=1e-5)
    assert same["best_iteration"] == alone.report["best_iteration"]
    argv = [
        "tune",
        "--front",
        "2",
        "--iters",
        "1000",
        "--patience",
        "1",
        "--resample-every",
        "1",
        "--n-train",
        "8",
    ]
    argv += ["--n-val", "16", "--T-train", "1", "--dt-train", "0.01", "--T-val", "1", "--no-progress"]
    assert main([*argv, "--baselines", "8", "--out", str(tmp_path)]) == 0
    points = json.loads((tmp_path / "front.json").read_text())
    # Random search and CMA-ES on the unit-factor objective, scored like the front's points; random
    # search keeps its start unless it finds better, so it is never worse than the start's loss.
    derivative_free = json.loads((tmp_path / "front_report.json").read_text())["derivative_free"]
    assert set(derivative_free) == {"random_search", "cma_es"}
    assert derivative_free["random_search"]["evaluations"] == 8
    assert derivative_free["cma_es"]["evaluations"] >= 8
    from tuning.optimize import held_out_score

    for point in derivative_free.values():  # each point's scores are its gains' (compiled already)
        again = held_out_score(hj.Gains(point["kp"], point["kd"], point["ki"]), config)
        assert point["val_mean_capped_ise"] == pytest.approx(again["val_mean_capped_ise"], rel=1e-5)
    assert len(points) == 2 and {
        "kp",
        "kd",
        "ki",
        "weights",
        "val_success_rate",
        "val_mean_capped_ise",
    } <= set(points[0])
    assert (
        tmp_path / "front.png"
    ).stat().st_size > 10_000 and "paper gains: success" in capsys.readouterr().out
    assert main([*argv, "--resume", "--out", str(tmp_path)]) == 2
    assert "not resumable" in capsys.readouterr().err


def test_adversarial_tuning_trains_on_the_worst_plants_and_reports_against_the_plain_tuner(tmp_path, capsys):
    """Two rounds: the worst plants found replace part of the training batch (the first loss is
    the mixed mean), the reported gains are the min over rounds of the worst found after them,
    and the held-out comparison with the plain tuner and the paper's gains is written. (The
    long-run problem on the falsify test's box: their programs are compiled already.)"""
    from tuning.objective import per_rollout_cost
    from tuning.optimize import make_objective, training_batch

    config = TuneConfig(**{**LONG_RUN, "patience": 1, "spread": 0.2, "beta_deg": 30.0})
    flags = ["--iters", "1000", "--n-train", "8", "--n-val", "16", "--T-train", "1", "--dt-train", "0.01",
             "--T-val", "1", "--spread", "0.2", "--beta-deg", "30", "--patience", "1"]  # fmt: skip
    flags.append("--no-progress")
    argv = ["tune", "--adversarial", "2", "--adversarial-starts", "2", "--adversarial-iters", "3",
            "--adversarial-tune-iters", "2", *flags]  # fmt: skip
    assert main([*argv, "--out", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    assert "tune --adversarial: 2 rounds" in out and "plain tuner:" in out
    report = json.loads((tmp_path / "gains.json").read_text())
    history = json.loads((tmp_path / "history.json").read_text())
    rounds = report["rounds"]
    assert [r["round"] for r in rounds] == [0, 1] and [h["round"] for h in history] == [0, 0, 1, 1]
    # The first loss is the mean over 6 plants of the random batch and the 2 reported pool plants,
    # rebuilt here from the report's cube points, at the starting gains.
    from tuning.objective import Batch, default_training_distribution

    objective = make_objective(config)
    start = objective.parametrization.inverse(hj.Gains(*config.init))
    box = default_training_distribution(None, 0.2, 30.0)
    random = training_batch(config, 0)
    pool = [box.case(box.at(jnp.asarray(p["z"]))) for p in rounds[0]["pool"]]
    cases = jax.tree_util.tree_map(lambda a, *b: jnp.concatenate([a[:6], jnp.stack(b)]), random.cases, *pool)
    costs = jax.jit(lambda u, b: per_rollout_cost(objective, u, b)[0])(start, Batch(cases, random.keys))
    assert history[0]["loss"] == pytest.approx(float(jnp.mean(costs)), rel=1e-5)
    assert rounds[0]["pool_mean_cost"] == pytest.approx(float(jnp.mean(costs[6:])), rel=1e-5)
    assert float(jnp.mean(costs[6:])) > float(jnp.mean(costs[:6]))  # the pool holds bad plants
    for p in rounds[0]["pool"]:
        assert 0.8 - 1e-6 <= p["plant"]["m_h"] <= 1.2 + 1e-6 and abs(p["beta_deg"]) <= 30 + 1e-4
    # One search per round boundary; the reported round has the lowest worst cost over all the
    # plants found.
    assert rounds[0]["searched_worst_cost_after"] == rounds[1]["searched_worst_cost_before"]
    worst = [r["worst_cost_over_all_found"] for r in rounds]
    assert report["chosen_round"] == int(np.argmin(worst))
    for r in rounds:  # the plants the search after a round found are among them (ideal sensors)
        assert r["worst_cost_over_all_found"] >= r["searched_worst_cost_after"] - 1e-4
    chosen = rounds[report["chosen_round"]]["gains_at_end"]
    assert [report[k] for k in ("kp", "kd", "ki")] == pytest.approx([chosen[k] for k in ("kp", "kd", "ki")])
    held = report["held_out"]
    assert set(held) == {"adversarial", "plain_tuner", "paper_gains"}
    plain = tune(config, progress=False)  # the CLI's plain run (compiled already)
    assert held["plain_tuner"]["kp"] == pytest.approx(float(plain.gains.kp))
    for row in held.values():
        assert np.isfinite(row["worst_case_cost"]) and np.isfinite(row["val_mean_capped_ise"])
    d = report["adversarial_minus_plain"]["mean_capped_ise"]
    a, p = (held[k]["val_mean_capped_ise"] for k in ("adversarial", "plain_tuner"))
    assert d == pytest.approx(a - p, abs=1e-4)
    assert (tmp_path / "adversarial.png").stat().st_size > 10_000
    # A finished run is not overwritten without --force; bad settings are one line each.
    for extra, message in (
        ([], "holds a tuning result"),
        (["--force", "--resume"], "not resumable"),
        (["--force", "--front", "2"], "--front and --adversarial"),
        (["--force", "--adversarial-starts", "8"], "must be below --n-train (8)"),
        (["--force", "--adversarial-tune-iters", "0"], "--adversarial-tune-iters must be between 1"),
        (["--force", "--resample-every", "2"], "resample_every must be 0"),
        (["--force", "--sigma", "0.1", "--gradient", "clipped"], "--sigma applies to --gradient smoothed"),
        (["--force", "--baselines", "4"], "--baselines applies to --front only"),
        (["--force", "--spread", "0", "--beta-deg", "0"], "has no volume"),
    ):
        assert main([*argv, *extra, "--out", str(tmp_path)]) == 2
        assert message in capsys.readouterr().err
    assert main(["tune", "--adversarial", "0", *flags, "--out", str(tmp_path / "new")]) == 2
    assert "--adversarial must be between 1 and 1000" in capsys.readouterr().err
    assert main(["tune", "--adversarial-starts", "2", *flags, "--out", str(tmp_path / "new")]) == 2
    assert "--adversarial-starts applies to --adversarial only" in capsys.readouterr().err


def test_tune_controller_lqi_tunes_the_weights_and_scores_them_against_the_default_design(tmp_path, capsys):
    """The tuner iterates on the LQI's log-weights (its gain redesigned by a differentiable
    Riccati solve at every step); the report gives the weights, the gain K they design, and
    the score against the default weights on the same held-out rollouts."""
    from hoopjax.control import DEFAULT_Q, DEFAULT_R, LQI, lqi
    from hoopjax.model import pendulum
    from hoopjax.sweeps import sweep
    from tuning.objective import default_training_distribution
    from tuning.problem import VALIDATION_SEED_OFFSET

    argv = ["tune", "--controller", "lqi", "--iters", "2", "--n-train", "8", "--n-val", "16",
            "--T-train", "2", "--T-val", "2", "--no-progress", "--cpu-devices", "1"]  # fmt: skip
    assert main([*argv, "--out", str(tmp_path)]) == 0
    report = json.loads((tmp_path / "gains.json").read_text())
    names = ("q_o_e", "q_omega_e", "q_theta_a", "q_omega_a", "q_xi", "r_tau")
    assert report["controller"] == "lqi" and "kp" not in report and set(names) <= set(report["units"])
    default = report["default_weights"]
    assert [default[k] for k in names] == pytest.approx([*DEFAULT_Q, DEFAULT_R], rel=1e-6)
    history = json.loads((tmp_path / "history.json").read_text())
    assert len(history) == 2 and set(names) <= set(history[0])
    # The reported K is the design of the reported weights (the numpy Riccati solve), and its
    # held-out score is the sweep of that controller.
    tuned = lqi(pendulum(), Q=[report[k] for k in names[:5]], R=report["r_tau"])
    assert report["K"] == pytest.approx(np.asarray(tuned.K).tolist(), rel=1e-4)
    config = TuneConfig(**{**report["config"], "init": tuple(report["config"]["init"])})
    controller = LQI(K=np.asarray(report["K"]), r=0.18)
    scored = sweep(default_training_distribution(None, config.spread, config.beta_deg), n=16,
                   seed=config.seed + VALIDATION_SEED_OFFSET, controller=controller,
                   T=2.0, dt=config.dt_train, progress=False)  # fmt: skip
    assert report["val_mean_capped_ise"] == pytest.approx(scored.summary["mean_capped_ise"], rel=1e-3)
    out = capsys.readouterr().out
    assert "tuned - default on the same 16 rollouts" in out and "q_o_e" in out
    for extra, message in (
        (["--gains", "1,2,3"], "--gains sets the PID's starting gains"),
        (["--front", "3"], "--front tunes the PID's gains"),
        (["--adversarial", "2"], "--adversarial tunes the PID's gains"),
    ):
        assert main([*argv, *extra, "--out", str(tmp_path / "x")]) == 2
        assert message in capsys.readouterr().err


def test_the_best_iterate_is_the_first_minimum_and_patience_counts_from_it():
    """tuning.best, which tune, the front, min-max tuning and falsify share: for K runs at once
    the kept iterate is each run's first minimum (first maximum with maximize), frozen runs keep
    theirs, and patience P is exhausted P iterations after the best."""
    from tuning import best as best_iterate

    rng = np.random.default_rng(0)
    values = rng.integers(0, 5, size=(12, 3)).astype(float)  # ties on purpose
    best = best_iterate.init(jnp.zeros((3, 2)), (3,))
    for it, row in enumerate(values):
        u = jnp.full((3, 2), float(it))
        best = best_iterate.update(best, u, row, it)
    first_min = values.argmin(axis=0)
    assert best.iteration.tolist() == first_min.tolist()
    assert np.asarray(best.u)[:, 0].tolist() == first_min.astype(float).tolist()
    assert best.value.tolist() == values.min(axis=0).tolist()
    worst = best_iterate.init(jnp.zeros(3), (3,), maximize=True)
    for it, row in enumerate(values):
        worst = best_iterate.update(
            worst, jnp.full(3, float(it)), row, it, maximize=True, active=[True, True, it < 4]
        )
    assert worst.iteration[:2].tolist() == values[:, :2].argmax(axis=0).tolist()
    assert worst.iteration[2] == values[:4, 2].argmax()  # frozen after iteration 3
    one = best_iterate.update(best_iterate.init(jnp.zeros(2)), jnp.ones(2), 1.0, 5)
    assert best_iterate.exhausted(one, 7, 3) == np.False_ and best_iterate.exhausted(one, 8, 3) == np.True_
    assert not best_iterate.exhausted(one, 10**6, 0)  # patience 0: never


def test_every_controller_the_commands_offer_has_a_parametrization_to_tune():
    from hoopjax.plants.hoop.defaults import CONTROLLERS
    from tuning.parametrization import PARAMETRIZATIONS, ControllerParametrization, for_controller

    assert tuple(PARAMETRIZATIONS) == CONTROLLERS
    for name in CONTROLLERS:
        parametrization = for_controller(name, hj.pendulum())
        assert isinstance(parametrization, ControllerParametrization)
        assert parametrization.controller_name == name


def test_a_tuning_problem_is_given_whole_or_as_its_parts():
    from tuning.problem import TuningProblem, as_problem

    problem = as_problem(TuneConfig(n_train=4))
    assert isinstance(problem, TuningProblem) and problem.nominal == hj.pendulum()
    assert as_problem(problem) is problem
    assert problem.objective.parametrization is problem.parametrization  # each made once
    with pytest.raises(ValueError, match="nominal model, hardware and description inside the TuningProblem"):
        as_problem(problem, nominal=hj.pendulum())
    with pytest.raises(ValueError, match="takes a TuneConfig or a TuningProblem, got dict"):
        as_problem({"iters": 3})
