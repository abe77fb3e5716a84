"""Plot training curves from a run's TensorBoard events.

    python -m hiercpg.plot RUN_DIR [RUN_DIR ...] --out curve.png [--tags Train/mean_reward ...] [--side_by_side]

Several run folders (a run and its resumed continuations) are drawn as segments over the iteration
axis, a dotted line where each resumed run starts; with --side_by_side they are separate runs compared
over the same iterations. rsl_rl's episode statistics (Train/*, Episode_*)
restart with the process and ramp up from zero over the first episode, so a resumed run's first episode
length of them (from its config.json) is left out.
"""

from __future__ import annotations

from pathlib import Path

from hiercpg.cli import ArgumentParser, fail

DEFAULT_TAGS = ("Train/mean_reward", "Train/mean_episode_length", "Episode_Reward/linear_velocity")


def read_scalars(run_dir: Path, tags: list[str]) -> dict[str, list[tuple[int, float]]]:
    """(iteration, value) series per tag of one run folder."""
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    accumulator = EventAccumulator(str(run_dir), size_guidance={"scalars": 0})
    accumulator.Reload()
    available = set(accumulator.Tags()["scalars"])
    return {tag: [(e.step, e.value) for e in accumulator.Scalars(tag)] for tag in tags if tag in available}


EPISODE_TAG_PREFIXES = ("Train/", "Episode_")


def episode_iterations(run_dir: Path) -> int:
    """PPO iterations of one full episode of the run (from its config.json; 0 if it has none)."""
    from hiercpg.rl.runner import run_config

    try:
        config = run_config(run_dir)
        env, train = config["env"], config["train"]
        policy_dt = env["physics_dt"] * env["decimation"]
        return round(env["episode_length_s"] / policy_dt / train["num_steps_per_env"])
    except (OSError, ValueError, KeyError, TypeError):
        return 0


def drop_restart(series: list[tuple[int, float]], iterations: int) -> list[tuple[int, float]]:
    """A resumed run's episode statistics without its first episode length: rsl_rl's episode buffers
    restart with the process and hold only episodes begun before it, so they ramp up from zero there."""
    if not series:
        return series
    start = series[0][0] + iterations
    return [(step, value) for step, value in series if step >= start]


UNITS = {
    "Episode_Reward/": "episode sum / s",  # the env logs each term's episode sum over the episode length in s
    "Train/mean_reward": "episode sum",
    "Train/mean_episode_length": "policy steps",
    "Curriculum/level_": "row",
    "Curriculum/share": "share",
    "Episode_Termination/": "share of episodes",
}


def axis_label(tags: list[str], one_axis: bool) -> str:
    """The y label of a panel: the tag's name and what it counts (so a reward is not read as m/s)."""
    units = {unit for tag in tags for prefix, unit in UNITS.items() if tag.startswith(prefix)}
    unit = f" [{units.pop()}]" if len(units) == 1 else ""
    return ("value" if one_axis else tags[0].split("/")[-1]) + unit


def main(argv: list[str] | None = None) -> Path:
    """Write the PNG; returns its path."""
    parser = ArgumentParser(prog="python -m hiercpg.plot", description=__doc__)
    parser.add_argument("runs", nargs="+", type=Path)
    parser.add_argument("--out", type=Path, required=True)
    parser.add_argument("--tags", nargs="+", default=list(DEFAULT_TAGS))
    parser.add_argument("--title", default="")
    parser.add_argument("--one_axis", action="store_true", help="all tags on one panel (e.g. the levels per type)")
    parser.add_argument("--side_by_side", action="store_true", help="the runs are separate runs, not one lineage")
    parser.add_argument("--ylim", type=float, nargs=2, metavar=("LOW", "HIGH"), help="y range of every panel")
    args = parser.parse_args(argv)
    for run in args.runs:
        if not run.is_dir():
            fail(f"run folder '{run}' does not exist")
    runs = [read_scalars(run, args.tags) for run in args.runs]
    continuations = [] if args.side_by_side else list(zip(args.runs, runs, strict=True))[1:]
    resumed_at = [min((series[0][0] for series in run.values() if series), default=None) for _, run in continuations]
    for path, run in continuations:
        skip = episode_iterations(path)
        for tag in run:
            if tag.startswith(EPISODE_TAG_PREFIXES):
                run[tag] = drop_restart(run[tag], skip)
    tags = [tag for tag in args.tags if any(tag in run for run in runs)]
    if not tags:
        fail(f"none of the tags {args.tags} is in {', '.join(map(str, args.runs))}")
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    panels = [tags] if args.one_axis else [[tag] for tag in tags]
    fig, axes = plt.subplots(len(panels), 1, figsize=(7, 2.2 * len(panels) + 0.6), sharex=True, squeeze=False)
    for ax, panel in zip(axes[:, 0], panels, strict=True):
        for t, tag in enumerate(panel):
            for r, (path, run) in enumerate(zip(args.runs, runs, strict=True)):
                if run.get(tag):
                    steps, values = zip(*run[tag], strict=True)
                    # One axis: a colour per tag, the runs of a lineage as its segments (labelled once).
                    # One tag per panel: a colour and a label per run.
                    color, label = (
                        (f"C{t}", tag.split("/")[-1] if r == 0 else None) if args.one_axis else (f"C{r}", path.name)
                    )
                    ax.plot(steps, values, linewidth=1.2, color=color, label=label)
        for first in resumed_at:
            if first is not None:
                ax.axvline(first, color="0.6", linewidth=0.8, linestyle=":")
        ax.set_ylabel(axis_label(panel, args.one_axis), fontsize=8)
        if args.ylim:
            ax.set_ylim(*args.ylim)
        ax.grid(alpha=0.3)
        if args.one_axis:
            ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0))
        elif len(runs) > 1:
            ax.legend(fontsize=7, loc="best")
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
