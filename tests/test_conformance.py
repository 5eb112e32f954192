"""Conformance: every registered plant, with each of its controllers, under every actuator and
timing the core offers, traces a loop step under jit, vmap and forward differentiation with the
right shapes, dtypes and state trees; a set of cases that holds every pair of (controller,
actuator, timing) values traces, compiles and runs whole rollouts with finite values and
derivatives; and a sweep runs.

The timings: continuous (the paper's); sampled at 100 Hz; sampled with one period of delay,
sensors (noise, encoders, estimated velocities) and friction. A covering case's program: the
batch's values and directional derivatives of (ISE, effort) along every float leaf at once.
"""

import dataclasses
import functools
import itertools

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import hoopjax as hj
from hoopjax import plants
from hoopjax.core import (
    AbstractActuator,
    AbstractController,
    AbstractPlant,
    init_loop_state,
    loop_step,
    rollout,
)

DT, STEPS = 0.005, 40
ACTUATORS = {"torque_source": hj.TorqueSource(tau_max=30.0), "dc_motor": hj.DCMotor()}
TIMINGS = ("continuous", "sampled", "sampled_delay_sensors_friction")


def actuators(example) -> tuple:
    """The core's actuators a plant takes (its example's ``actuators``; default every one)."""
    return tuple(example.get("actuators", ACTUATORS))


def cases():
    for name in plants.names():
        example = plants.load(name).examples.conformance()
        for controller, actuator, timing in itertools.product(
            example["controllers"], actuators(example), TIMINGS
        ):
            yield pytest.param(
                name, controller, actuator, timing, id=f"{name}-{controller}-{actuator}-{timing}"
            )


def closed_loop(name, controller, actuator, timing):
    example = plants.load(name).examples.conformance()
    system = hj.ClosedLoop(
        plant=example["plant"],
        controller=example["controllers"][controller],
        reference=example["reference"],
        actuator=ACTUATORS[actuator],
    )
    if timing != "continuous":
        hardware = hj.Hardware(
            actuator=ACTUATORS[actuator], timing=hj.sampled(100.0, DT, delay=int(timing != "sampled"))
        )
        if timing == "sampled_delay_sensors_friction":  # the sensors a plant has (None: none)
            hardware = hj.Hardware(
                actuator=hardware.actuator,
                sensors=example["sensors"],
                friction=example["friction"],
                timing=hardware.timing,
            )
        system = system.with_hardware(hardware)
    return jax.tree_util.tree_map(lambda x: jnp.asarray(x, jnp.float64), system), example


def test_every_plant_is_registered_with_its_folder_and_components():
    assert plants.names() and plants.DEFAULT_PLANT in plants.names()
    for name in plants.names():
        package = plants.load(name)
        assert issubclass(package.PLANT, AbstractPlant) and package.PLANT.name == name
        example = package.examples.conformance()
        assert isinstance(example["plant"], package.PLANT)
        assert all(isinstance(c, AbstractController) for c in example["controllers"].values())
        # A robot file's tables are the plant's own types: [noise] its Noise, [friction] its Friction.
        assert package.defaults.NOISE_CHANNELS == package.Noise._fields
        assert package.defaults.FRICTION_FIELDS == tuple(f.name for f in dataclasses.fields(package.Friction))
    assert all(isinstance(a, AbstractActuator) for a in ACTUATORS.values())
    with pytest.raises(ValueError, match="unknown model 'wheel'; known: hoop, sphere"):
        plants.load("wheel")


@functools.cache
def programs(name, controller, actuator, timing):
    """(system, x0, batch, the traced program of the batch's values and directional derivatives
    of (ISE, effort)); traced once per case, for both tests that use it."""
    system, example = closed_loop(name, controller, actuator, timing)
    hj.simulation.validate_system(system, dt=DT, n_steps=STEPS)
    x0 = jax.tree_util.tree_map(lambda v: jnp.asarray(v, jnp.float64), example["x0"])

    def costs(s):
        m = rollout(s, x0, DT, STEPS, record=False)[1]
        return jnp.stack([m.ise, m.effort])

    def values_and_directional_derivatives(s):
        tangent = jax.tree_util.tree_map(jnp.ones_like, s)
        return jax.jvp(costs, (s,), (tangent,))

    batch = hj.utils.batch(system, {k: jnp.asarray(v, jnp.float64) for k, v in example["batch"].items()})
    return system, x0, batch, jax.jit(jax.vmap(values_and_directional_derivatives)).trace(batch)


@functools.cache
def step_program(name, controller, actuator, timing):
    """(system, x0, the traced program of one loop step's plant state and its directional
    derivative along every parameter, vmapped over the batch)."""
    system, example = closed_loop(name, controller, actuator, timing)
    hj.simulation.validate_system(system, dt=DT, n_steps=STEPS)
    x0 = jax.tree_util.tree_map(lambda v: jnp.asarray(v, jnp.float64), example["x0"])

    def stepped_and_derivative(s):
        tangent = jax.tree_util.tree_map(jnp.ones_like, s)
        return jax.jvp(lambda s_: loop_step(s_, init_loop_state(s_, x0), DT)[0].plant, (s,), (tangent,))

    batch = hj.utils.batch(system, {k: jnp.asarray(v, jnp.float64) for k, v in example["batch"].items()})
    return system, x0, jax.jit(jax.vmap(stepped_and_derivative)).trace(batch)


@pytest.mark.parametrize("name,controller,actuator,timing", list(cases()))
def test_every_combination_traces_under_jit_vmap_and_derivatives_and_keeps_its_trees(
    name, controller, actuator, timing
):
    """Tracing only (no compile): shapes, dtypes and trees of every combination. Every triple of
    (controller, actuator, timing) traces a loop step and its derivative under vmap; the covering
    set, which holds every pair, traces its whole rollout (the scan, health checks and monitors
    around the steps), compiled and run below."""
    n = len(next(iter(plants.load(name).examples.conformance()["batch"].values())))
    if (name, controller, actuator, timing) in COVERING:
        system, x0, _, traced = programs(name, controller, actuator, timing)
        values, derivatives = traced.out_info
        assert values.shape == derivatives.shape == (n, 2) and values.dtype == jnp.float64
    else:
        system, x0, traced = step_program(name, controller, actuator, timing)
        for value, derivative in zip(*map(jax.tree_util.tree_leaves, traced.out_info), strict=True):
            assert value.shape == derivative.shape and value.shape[:1] == (n,)
            assert value.dtype == derivative.dtype == jnp.float64
        # A plant that asks for RK4's stages as one loop gets it: a scan of four in the step.
        assert (4 in scan_lengths(traced.jaxpr.jaxpr)) == system.plant.rolled_rk4
    # State trees: one step of the loop returns the structure, shapes and dtypes it was given.
    initial = jax.eval_shape(lambda s: init_loop_state(s, x0), system)
    stepped = jax.eval_shape(lambda s, state: loop_step(s, state, DT)[0], system, initial)
    assert jax.tree_util.tree_structure(stepped) == jax.tree_util.tree_structure(initial)
    for a, b in zip(jax.tree_util.tree_leaves(stepped), jax.tree_util.tree_leaves(initial), strict=True):
        assert a.shape == b.shape and a.dtype == b.dtype


@pytest.mark.parametrize("timing", ["continuous", "sampled_delay_sensors_friction"])
def test_loop_signals_are_the_step_s_signals_without_the_step(timing):
    """What a rollout records at its end (``loop_signals``) equals, bit for bit, the signals
    ``loop_step`` returns from the same state: at a control instant (k = 0) and between (k = 1).
    The core's code, the same for every plant: the default plant's loop checks it."""
    from hoopjax.core._loop import loop_signals

    system, example = closed_loop(plants.DEFAULT_PLANT, "pid", "torque_source", timing)
    x0 = jax.tree_util.tree_map(lambda v: jnp.asarray(v, jnp.float64), example["x0"])

    @jax.jit
    def both(s):
        first = init_loop_state(s, x0)
        second = loop_step(s, first, DT)[0]
        return [(loop_step(s, state, DT)[1], loop_signals(s, state, DT)) for state in (first, second)]

    for stepped, recorded in both(system):
        for a, b in zip(jax.tree_util.tree_leaves(stepped), jax.tree_util.tree_leaves(recorded), strict=True):
            np.testing.assert_array_equal(a, b)


def scan_lengths(jaxpr) -> set[int]:
    """The lengths of every ``scan`` in ``jaxpr`` and the jaxprs inside it."""
    lengths = set()
    for eqn in jaxpr.eqns:
        if eqn.primitive.name == "scan":
            lengths.add(eqn.params["length"])
        for param in eqn.params.values():
            for sub in param if isinstance(param, tuple | list) else (param,):
                inner = getattr(sub, "jaxpr", None)
                if inner is not None:
                    lengths |= scan_lengths(getattr(inner, "jaxpr", inner))
    return lengths


def covering(example) -> list[tuple[str, str, str]]:
    """One case per (timing, actuator) pair, the controllers in turn: with two controllers every
    pair of (controller, actuator, timing) values is in some case (with one actuator, every
    controller with every timing)."""
    names = tuple(example["controllers"])
    kinds = actuators(example)
    if len(kinds) == 1:
        return list(itertools.product(names, kinds, TIMINGS))
    return [
        (names[(i + j) % len(names)], actuator, timing)
        for i, timing in enumerate(TIMINGS)
        for j, actuator in enumerate(kinds)
    ]


COVERING = [
    (name, *case) for name in plants.names() for case in covering(plants.load(name).examples.conformance())
]


@pytest.mark.parametrize("name", plants.names())
def test_the_covering_set_covers_every_pair(name):
    example = plants.load(name).examples.conformance()
    controllers = tuple(example["controllers"])
    cases = [case[1:] for case in COVERING if case[0] == name]
    if len(controllers) > 2:
        pytest.skip("with more than two controllers the turns cover only some pairs")
    for first, second in itertools.combinations(range(3), 2):
        axes = (controllers, actuators(example), TIMINGS)
        wanted = set(itertools.product(axes[first], axes[second]))
        assert wanted == {(case[first], case[second]) for case in cases}


@pytest.mark.parametrize("name,controller,actuator,timing", COVERING)
def test_a_combination_runs_with_finite_values_and_derivatives(name, controller, actuator, timing):
    _, _, batch, traced = programs(name, controller, actuator, timing)
    values, derivatives = traced.lower().compile()(batch)
    assert np.all(np.isfinite(values)) and np.all(np.isfinite(derivatives))
    assert np.all(values[:, 0] > 0)  # the example starts away from its reference
    assert np.any(derivatives != 0)  # the derivatives see the parameters


@pytest.mark.parametrize("name", plants.names())
def test_a_sixty_four_rollout_sweep_runs_with_the_full_hardware(name):
    """Through the plant's own default distribution (the hoop's LQI sweep is a golden:
    tests/test_goldens.py)."""
    from hoopjax.sweeps import sweep

    example = plants.load(name).examples.conformance()
    system, _ = closed_loop(name, "pid", actuators(example)[-1], "sampled_delay_sensors_friction")
    distribution = plants.load(name).distributions.box()
    result = sweep(
        distribution,
        n=64,
        T=1.0,
        dt=DT,
        controller=system.controller,
        hardware=system.hardware,
        progress=False,
        dtype="float64",
    )
    assert result.summary["n"] == 64 and np.all(np.isfinite(result.metrics["ise"]))
    assert set(np.unique(result.metrics["status"])) <= {int(s) for s in hj.Status}
    excursion = result.metrics["max_excursion"]  # the plant's excursion toward failing, in [0, 1]
    assert np.all((excursion >= 0) & (excursion <= 1))


@pytest.mark.parametrize("name", plants.names())
def test_every_plant_s_identification_hooks_fit_its_own_loop(name):
    """What ``hoopjax identify`` asks of a plant's folder: every named parameter's path exists in
    the plant's loop (friction included once asked), every combination is finite on the plant,
    the state guessed from its own sensor channels has the plant state's structure, and the
    quantization steps name measured channels. (No rollout: the hooks alone.)"""
    from hoopjax._pytree import get_at
    from hoopjax.identify import resolve_parameters

    package = plants.load(name)
    if not plants.provides(name, "identification"):
        pytest.skip(f"the {name} has no identification")
    hooks = package.identification
    system, example = closed_loop(name, "pid", "dc_motor", "sampled_delay_sensors_friction")
    parameters, system = resolve_parameters(package, list(hooks.PARAMETERS), system)
    for p in parameters:
        assert np.all(np.isfinite(np.asarray(get_at(system, p.path)))), p.name
    values = hooks.values_of(system.plant)
    for text, (function, unit) in hooks.COMBINATIONS.items():
        assert np.isfinite(float(function(values))) and unit, text
    x = system.plant.initial_state(example["x0"])
    channels = list(package.defaults.NOISE_CHANNELS)  # the log's channels: fields of the reported state
    reported = system.plant.report_state(x, 0.0)
    guess = hooks.guess_state({c: getattr(reported, c) for c in channels}, {}, system.plant)
    assert jax.tree_util.tree_structure(guess) == jax.tree_util.tree_structure(x)
    assert set(hooks.quantization_steps(4096, system.plant)) <= set(channels)
    assert set(hooks.DEFAULT_NOISE) <= set(channels)


def test_the_core_imports_no_plant_and_the_engines_only_the_registry():
    """The generic core loads without any robot's folder; the sweep engine and the robot file
    load only the registry, which names the folders (a fresh interpreter each; ``hoopjax.sweeps``
    itself loads its names on first use)."""
    import subprocess
    import sys

    for module, expected in (("hoopjax.core", "[]"), ("hoopjax.sweeps._sweep", "['hoopjax.plants']"),
                             ("hoopjax.robot", "['hoopjax.plants']")):  # fmt: skip
        code = (
            f"import sys, {module}; print(sorted(m for m in sys.modules if m.startswith('hoopjax.plants')))"
        )
        out = subprocess.run(
            [sys.executable, "-c", code], capture_output=True, text=True, timeout=120, check=True
        )
        assert out.stdout.strip() == expected, (module, out.stdout)


@pytest.mark.skipif(
    not any(__import__("shutil").which(c) for c in ("cc", "gcc", "clang")), reason="needs a C compiler"
)
@pytest.mark.parametrize("name", plants.names())
def test_every_controller_of_every_plant_exports_to_c_equal_to_its_program(tmp_path, name):
    """Each controller, with each actuator's limit, goes through the plant's ``export`` interface
    to C that compiles under the strict flags and equals the controller on a random sequence."""
    from hoopjax.export import CLibrary, ControllerProgram, compile_library, generate, relative_difference

    package = plants.load(name)
    if not plants.provides(name, "export"):
        pytest.skip(f"the {name} has no C export")
    example = package.examples.conformance()
    like = example["plant"].initial_state(example["x0"])
    rng = np.random.default_rng(0)
    n_y = len(jax.tree_util.tree_leaves(like))
    for (controller, law), (actuator, device) in itertools.product(
        example["controllers"].items(), ACTUATORS.items()
    ):
        program = ControllerProgram(
            law,
            device,
            example["plant"],
            like,
            period_steps=2,
            dt=0.005,
            interface=package.export.interface(controller),
        )
        folder = tmp_path / f"{controller}-{actuator}"
        folder.mkdir()
        generate(program, "conformance", "test").write(folder)
        prefix = program.interface.prefix
        library = CLibrary.for_program(program, compile_library(folder / f"{prefix}.c", folder / "lib.so"))
        ys = rng.normal(size=(50, n_y))
        refs = rng.normal(size=(50, len(program.interface.reference)))
        expected, _ = program.replay(ys[0], ys, refs)
        assert relative_difference(library.replay(ys[0], ys, refs), expected) < 1e-12, (controller, actuator)
