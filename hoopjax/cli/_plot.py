"""``hoopjax plot``: redraw a run saved by ``simulate``."""

from __future__ import annotations

from hoopjax.cli._errors import UsageError
from hoopjax.cli._outputs import output_file
from hoopjax.cli._problem import load_any_run


def register(sub, helpers) -> None:
    p = sub.add_parser(
        "plot", help="draw a run saved by simulate (position, error, velocity, actuator, torque)"
    )
    p.add_argument("run_file", metavar="RUN.npz", help="a file written by hoopjax simulate")
    p.add_argument("--out", required=True, help="output figure, .png or .pdf")
    p.set_defaults(run=run)


def run(args) -> int:
    out = output_file(args.out, "--out")
    if out.suffix not in (".png", ".pdf"):
        raise UsageError(f"--out must name a .png or .pdf file, got {args.out!r}")
    plant, arrays, config = load_any_run(args.run_file)
    plant.plots.save(arrays, config, plant.plots.metrics_of(arrays), out)
    print(f"wrote {out}")
    return 0
