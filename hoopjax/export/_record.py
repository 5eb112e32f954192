"""The control instants of a recorded run: what the controller read at each of them.

A sampled loop's controller reads, at step ``k = j m`` (``m`` plant steps a period), the
sensors' measurement of the plant state ``x_k`` and the reference's derivatives at
``t_k = k dt``. :func:`control_instants` recomputes those readings from a
:class:`~hoopjax.core.Trajectory`'s recorded states with the loop's own sensors and keys
(``fold_in(key(seed), k)``, as :func:`hoopjax.core.simulate` and the loop draw them), so
test vectors hold the measurement the controller was given, quantized, noisy or
estimated, not the true state.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np

from hoopjax.core import ClosedLoop, Trajectory


def control_instants(system: ClosedLoop, trajectory: Trajectory, dt: float, seed: int = 0):
    """``(t, ys, refs)`` at the control instants of ``trajectory`` (numpy, in its precision):
    the times (s), the measured plant states (one row per instant, the plant state's leaves)
    and the reference's (position, velocity, acceleration)."""
    timing = system.timing
    if not timing.sampled:
        raise ValueError("a continuous controller has no control instants: give a control rate")
    m = timing.period_steps
    steps = np.arange(0, trajectory.t.shape[0] - 1, m)  # the last sample ends the run
    states = system.plant.initial_state(trajectory.states)
    dtype = jnp.result_type(jax.tree_util.tree_leaves(states)[0])
    dt_ = jnp.asarray(dt, dtype)
    at = [jax.tree_util.tree_map(lambda leaf, k=int(k): leaf[k], states) for k in steps]
    if system.sensors is None:
        measured = at
    else:
        key = jax.random.key(seed)
        sensor_state = system.sensors.init(system.plant, at[0])

        def read(sensor_state, x, k):  # as the loop's control instant reads at step k
            return system.sensors.measure(sensor_state, system.plant, x, jax.random.fold_in(key, k), m * dt_)

        measure = jax.jit(read)
        measured = []
        for k, x in zip(steps, at, strict=True):
            y, sensor_state = measure(sensor_state, x, jnp.asarray(k, jnp.int32))
            measured.append(y)
    ys = np.stack([np.stack([np.asarray(v) for v in jax.tree_util.tree_leaves(y)]) for y in measured])
    t = jnp.asarray(steps, dtype) * dt_  # as the loop's t = k dt
    refs = np.stack([np.asarray(r) for r in jax.vmap(system.reference.derivatives)(t)], axis=1)
    return np.asarray(t), ys, refs
