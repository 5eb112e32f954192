"""The benchmark entry point, and that the comparison baselines simulate the same closed loop."""

import importlib.util
import pathlib

import jax.numpy as jnp
import numpy as np

import hoopjax as hj
from hoopjax.bench import run_benchmark
from hoopjax.model import PARAM_FIELDS
from hoopjax.simulation import State, closed_loop, vector_field

ROOT = pathlib.Path(__file__).resolve().parent.parent


def load_baselines():
    spec = importlib.util.spec_from_file_location("baselines", ROOT / "experiments" / "baselines.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_numpy_baseline_is_the_same_closed_loop():
    baselines = load_baselines()
    rng = np.random.default_rng(5)
    nominal = hj.pendulum()
    nominal_tuple = tuple(float(getattr(nominal, k)) for k in PARAM_FIELDS)
    for _ in range(20):
        plant = nominal.scaled(rng.uniform(0.5, 1.5))
        beta = rng.uniform(-0.3, 0.3)
        state = rng.normal(size=5) * np.array([2, 2, 2, 10, 1])
        controller = hj.Controller(hj.Gains(16.0, 7.0, 4.0), nominal)
        system = closed_loop(plant, controller, hj.fixed_point(1.0), beta)
        ours, _ = vector_field(system, State(*(jnp.float64(v) for v in state)), jnp.float64(0.0))
        row = [float(getattr(plant, k)) for k in PARAM_FIELDS] + [beta]
        theirs = baselines.closed_loop_rhs(*state, *row, nominal_tuple, 16.0, 7.0, 4.0, 1.0)
        np.testing.assert_allclose(np.array(theirs), np.array(ours), rtol=1e-12, atol=1e-12)


def test_run_benchmark_reports_throughput():
    result = run_benchmark(n=16, steps=5, repeats=1)
    assert result["n"] == 16 and result["steps"] == 5 and result["dtype"] == "float32"
    assert result["rollout_steps_per_s"] > 0 and result["compile_time_s"] > 0
    assert result["devices"] >= 1 and len(result["run_times_s"]) == 1
