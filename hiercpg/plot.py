"""Plot training curves from a run's TensorBoard events.

    python -m hiercpg.plot RUN_DIR [RUN_DIR ...] --out curve.png [--tags Train/mean_reward ...]

Several run folders (a run and its resumed continuation) are drawn as one curve over iterations.
"""

from __future__ import annotations

from pathlib import Path

from hiercpg.cli import ArgumentParser, fail

DEFAULT_TAGS = ("Train/mean_reward", "Train/mean_episode_length", "Episode_Reward/linear_velocity")


def read_scalars(run_dirs: list[Path], tags: list[str]) -> dict[str, list[tuple[int, float]]]:
    """(iteration, value) series per tag, merged over the runs in order."""
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    series: dict[str, dict[int, float]] = {tag: {} for tag in tags}
    for run in run_dirs:
        accumulator = EventAccumulator(str(run), size_guidance={"scalars": 0})
        accumulator.Reload()
        available = set(accumulator.Tags()["scalars"])
        for tag in tags:
            if tag in available:
                series[tag].update({event.step: event.value for event in accumulator.Scalars(tag)})
    return {tag: sorted(points.items()) for tag, points in series.items() if points}


def main(argv: list[str] | None = None) -> Path:
    """Write the PNG; returns its path."""
    parser = ArgumentParser(prog="python -m hiercpg.plot", description=__doc__)
    parser.add_argument("runs", nargs="+", type=Path)
    parser.add_argument("--out", type=Path, required=True)
    parser.add_argument("--tags", nargs="+", default=list(DEFAULT_TAGS))
    parser.add_argument("--title", default="")
    args = parser.parse_args(argv)
    for run in args.runs:
        if not run.is_dir():
            fail(f"run folder '{run}' does not exist")
    series = read_scalars(args.runs, args.tags)
    if not series:
        fail(f"none of the tags {args.tags} is in {', '.join(map(str, args.runs))}")
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(len(series), 1, figsize=(7, 2.4 * len(series)), sharex=True, squeeze=False)
    for ax, (tag, points) in zip(axes[:, 0], series.items(), strict=True):
        steps, values = zip(*points, strict=True)
        ax.plot(steps, values, linewidth=1.2)
        ax.set_ylabel(tag.split("/")[-1], fontsize=8)
        ax.grid(alpha=0.3)
    axes[-1, 0].set_xlabel("PPO iteration")
    if args.title:
        fig.suptitle(args.title, fontsize=10)
    fig.tight_layout()
    args.out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(args.out, dpi=120)
    print(f"plot: wrote {args.out}")
    return args.out


if __name__ == "__main__":
    main()
