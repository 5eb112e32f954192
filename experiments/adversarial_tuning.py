"""Min-max tuning against the plain tuner, on the ±20 % box: `hoopjax tune --adversarial`.

Runs the command (its defaults: 4 rounds of 16 searches x 10 ascent steps, 30 tuning
iterations after each; the plain tuner with patience 30) and keeps its report and figure:
docs/results/adversarial_box_20pct.json and docs/figures/adversarial_box_20pct.png.

    python experiments/adversarial_tuning.py [--spread 0.2] [--rounds 4] [extra tune flags ...]
"""

from __future__ import annotations

import argparse
import pathlib
import shutil
import sys
import tempfile

from hoopjax.cli import main as hoopjax

ROOT = pathlib.Path(__file__).resolve().parent.parent


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--spread", default="0.2")
    ap.add_argument("--rounds", default="4")
    ap.add_argument("--tag", default="box_20pct")
    args, extra = ap.parse_known_args(argv)
    with tempfile.TemporaryDirectory() as tmp:
        out = pathlib.Path(tmp) / "adversarial"
        argv = ["tune", "--adversarial", args.rounds, "--spread", args.spread, *extra, "--out", str(out)]
        code = hoopjax(argv)
        if code:
            return code
        shutil.copyfile(out / "gains.json", ROOT / "docs" / "results" / f"adversarial_{args.tag}.json")
        shutil.copyfile(out / "adversarial.png", ROOT / "docs" / "figures" / f"adversarial_{args.tag}.png")
    return 0


if __name__ == "__main__":
    sys.exit(main())
