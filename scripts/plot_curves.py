"""Training curves of one or more runs from their tensorboard logs, as one PNG.

    python scripts/plot_curves.py logs/go2_jump/RUN_A logs/go2_jump/RUN_B --out curves.png

Runs given in order are read as one run continued with --resume (their iteration axes follow on);
`--label NAME=DIR[,DIR...]` plots separate methods side by side instead. Panels: mean episode
length (with the 950 line of the paper's "training steps"), mean reward, and the measured jump
apex and distance per jump, each against the PPO iteration; for a box-jump run also the box
curriculum's mean height and the share of episodes that ended on the box.
"""
import os
import sys

from legged_srl.cli import ArgumentParser, writable_file
from legged_srl.eval.curves import CONVERGED_LENGTH, EPISODE_LENGTH, read_run

PANELS = [(EPISODE_LENGTH, "mean episode length"), ("Train/mean_reward", "mean reward"),
          ("/jump/apex", "apex (m)"), ("/jump/distance", "distance per jump (m)")]
BOX_PANELS = [("/terrain/box_height", "box height, curriculum mean (m)"), ("/terrain/on_box", "episodes ended on the box")]


def main(argv=None):
    p = ArgumentParser(description="Plot training curves from run directories.")
    p.add_argument("runs", nargs="*", help="run directories of one run, in resume order")
    p.add_argument("--label", action="append", default=[], metavar="NAME=DIR[,DIR...]",
                   help="one method's run(s); repeat to compare methods")
    p.add_argument("--out", default="curves.png")
    args = p.parse_args(argv)
    groups = [(os.path.basename(os.path.normpath(args.runs[-1])), args.runs)] if args.runs else []
    for item in args.label:
        if "=" not in item:
            p.error(f"--label {item!r}: expected NAME=DIR[,DIR...]")
        name, dirs = item.split("=", 1)
        groups.append((name, dirs.split(",")))
    if not groups:
        p.error("give run directories or --label NAME=DIR")
    writable_file(args.out, p, "--out")
    try:
        data = [(name, read_run(dirs, [tag for tag, _ in PANELS + BOX_PANELS])) for name, dirs in groups]
    except ValueError as e:
        p.error(str(e))
    panels = PANELS + [(tag, title) for tag, title in BOX_PANELS if any(c[tag][0] for _, c in data)]
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, len(panels), figsize=(4.2 * len(panels), 3.2))
    for ax, (tag, title) in zip(axes, panels):
        for name, curves in data:
            ax.plot(*curves[tag], label=name, lw=1)
        if tag == EPISODE_LENGTH:
            ax.axhline(CONVERGED_LENGTH, color="k", ls="--", lw=0.8)
        ax.set_title(title)
        ax.set_xlabel("PPO iteration")
    axes[0].legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(args.out, dpi=110)
    print(f"wrote {args.out} ({len(panels)} panels)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
