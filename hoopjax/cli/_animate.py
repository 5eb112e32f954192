"""``hoopjax animate``: a GIF of a run saved by ``simulate``."""

from __future__ import annotations

from hoopjax.cli._errors import UsageError
from hoopjax.cli._outputs import output_file
from hoopjax.cli._problem import load_any_run


def register(sub, helpers) -> None:
    p = sub.add_parser("animate", help="animate a run saved by simulate (GIF)")
    p.add_argument("run_file", metavar="RUN.npz", help="a file written by hoopjax simulate")
    p.add_argument("--out", required=True, help="output .gif file")
    p.add_argument(
        "--fps",
        type=int,
        default=10,
        help="frames per second (default 10; at most 200 frames, so long runs play sped up)",
    )
    p.set_defaults(run=run)


def run(args) -> int:
    out = output_file(args.out, "--out", suffix=".gif")
    if not 1 <= args.fps <= 60:
        raise UsageError(f"--fps must be between 1 and 60, got {args.fps}")
    plant, arrays, config = load_any_run(args.run_file)
    frames = plant.animation.save_gif(arrays, config, out, fps=args.fps)
    duration = float(arrays["t"][-1] - arrays["t"][0])
    _, speed = plant.animation.frame_count(duration, args.fps)
    pace = (f", {speed:.2g}x real time: at most {plant.animation.MAX_FRAMES} frames"
            if speed > 1.05 else ", real time")  # fmt: skip
    print(f"wrote {out} ({frames} frames at {args.fps} per second{pace})")
    return 0
