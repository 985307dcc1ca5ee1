#!/usr/bin/env python3
"""Compares a scene as all rigid, all particles and hybrid from Python, and plots energy,
momentum and step time with matplotlib into PNGs.

    PYTHONPATH=build/hybrid/python /usr/bin/python3 demos/compare.py --scene drop --out out/py

(or, after `cmake --install build`, just `python3 demos/compare.py`). Not run by demos/run.
"""
import argparse
import os

import matplotlib

matplotlib.use("Agg")  # files only, no display needed
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

import chimera  # noqa: E402

PLOTS = [
    ("energy.png", "total energy (kinetic + potential)", "J", lambda t: t["energy"]),
    ("momentum.png", "linear momentum |p|", "kg m/s",
     lambda t: np.sqrt(t["px"] ** 2 + t["py"] ** 2 + t["pz"] ** 2)),
    ("step_time.png", "step time (all stages)", "ms", lambda t: t["ms_total"]),
]


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--scene", default="drop", help="bundled scene name or .json path")
    parser.add_argument("--seconds", type=float, default=0.0, help="<= 0: the scene's own")
    parser.add_argument("--out", default="out/python", help="folder for the PNGs")
    args = parser.parse_args()

    scene = chimera.load_scene(args.scene)
    result = chimera.compare(scene, args.seconds)
    print(result.table)
    os.makedirs(args.out, exist_ok=True)
    for file, title, unit, value in PLOTS:
        fig, ax = plt.subplots(figsize=(8, 4.5))
        for mode, timeline in result.timeline.items():
            ax.plot(timeline["time"], value(timeline), label=mode)
        ax.set_title(f"{scene.name}: {title}")
        ax.set_xlabel("time (s)")
        ax.set_ylabel(unit)
        ax.grid(alpha=0.3)
        ax.legend()
        fig.tight_layout()
        path = os.path.join(args.out, file)
        fig.savefig(path, dpi=100)
        plt.close(fig)
        print("wrote", path)
    for mode, run in result.summary["runs"].items():
        e = run["energy"]
        print(f"{mode:9s} energy drift {100 * e['drift']:+.1f} %, rise5 {e['maxRise5']:.3g} J, "
              f"switches {run['switches']['total']}")


if __name__ == "__main__":
    main()
