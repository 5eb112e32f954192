"""The sphere's scenarios as one result: for each, its figure (path, error with its settling band,
torques with their limits, the pendulum's tilt; PNG and PDF), its GIF (top and side view) if
asked, and ``summary.json`` with its figures of merit and their units. Everything is committed as
one result (:class:`hoopjax._io.ResultFiles`), what ``hoopjax reproduce --model sphere`` writes.
"""

from __future__ import annotations

import json
import pathlib

from hoopjax._io import ResultFiles
from hoopjax.core import NONFINITE_START_MESSAGE, nonfinite_from_the_start
from hoopjax.plants.sphere.scenarios import SCENARIOS, SphereScenario, scenario, summarize, to_npz_dict

FIGURE_FORMATS = ("png", "pdf")
#: Units of the per-scenario fields of summary.json.
UNITS = {
    "ise": "m^2 s",
    "rms_error": "m",
    "settling_time_2pct": "s",
    "settling_band": "m",
    "final_abs_error": "m",
    "max_abs_omega_a": "rad/s",
    "max_abs_tau": "N m (largest torque of any motor)",
}


def reproduce(
    out_dir,
    *,
    scenarios: dict[str, SphereScenario] | None = None,
    dtype=None,
    config: dict | None = None,
    animate: bool = True,
    progress: bool = False,
) -> dict:
    """Run the scenarios (default: the three, with their defaults) and commit ``NAME.png``,
    ``NAME.pdf``, ``NAME.gif`` (if ``animate``), ``summary.json`` (and ``config.json``) into
    ``out_dir`` as one result. Returns the summary. ``progress``: a bar on stderr."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from tqdm.auto import tqdm

    from hoopjax._io import rounded
    from hoopjax.plants.sphere import animation, plots

    out = pathlib.Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    scenarios = scenarios or {name: scenario(name) for name in SCENARIOS}
    hardware = (config or {}).get("hardware")
    summary = {}
    bar = tqdm(
        total=len(scenarios) * (2 if animate else 1), disable=not progress, desc="reproduce", leave=False
    )
    with ResultFiles(out, "reproduce") as files, bar:
        for name, sc in scenarios.items():
            bar.set_postfix_str(f"simulating {name}")
            trajectory = sc.run(dtype=dtype)
            m = trajectory.metrics
            if nonfinite_from_the_start(m.status, m.failure_time, sc.dt):
                raise ValueError(f"{name}: {NONFINITE_START_MESSAGE}")
            summary[name] = summarize(trajectory, sc.T)
            arrays = to_npz_dict(trajectory)
            described = {"scenario": name, **sc.describe(), "hardware": hardware}
            fig = plots.draw(arrays, described)
            for fmt in FIGURE_FORMATS:
                files.savefig(fig, f"{name}.{fmt}", dpi=110)
            plt.close(fig)
            bar.update(1)
            if animate:
                bar.set_postfix_str(f"animating {name}")
                gif = animation.saver(files.path(f"{name}.gif"))
                animation.render(arrays, described, gif, title=plots.title(described))
                bar.update(1)
        document = {**rounded(summary), "units": UNITS}
        if config is not None:
            document["config"] = config
            files.write_bytes("config.json", (json.dumps(config, indent=2) + "\n").encode())
        files.write_bytes("summary.json", (json.dumps(document, indent=2) + "\n").encode())
    return document
