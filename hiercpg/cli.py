"""Command-line handling shared by train.py, play.py and the hiercpg.* tools.

Bad input ends with one line on stderr and exit code 2, before anything is written.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import math
import sys
from collections.abc import Iterator
from pathlib import Path
from typing import NoReturn


class UsageError(Exception):
    """Bad user input; reported as one line, exit code 2."""


class HelpFormatter(argparse.RawDescriptionHelpFormatter, argparse.ArgumentDefaultsHelpFormatter):
    """Descriptions keep their line breaks (lists of files stay lists); every option shows its default,
    unless its help already says what the default is."""

    def _get_help_string(self, action: argparse.Action) -> str:
        text = action.help or ""
        return text if "default" in text else super()._get_help_string(action)


class ArgumentParser(argparse.ArgumentParser):
    """argparse with a one-line error (no usage dump), exit code 2, and the help layout above."""

    def __init__(self, *args: object, **kwargs: object) -> None:
        kwargs.setdefault("formatter_class", HelpFormatter)
        super().__init__(*args, **kwargs)

    def error(self, message: str) -> NoReturn:
        fail(f"{self.prog}: {message}")


@contextlib.contextmanager
def one_line_errors() -> Iterator[None]:
    """Every tool's body: bad input (UsageError, ValueError and its CheckpointError) as one `error:` line and
    exit code 2; Ctrl-C, start-up included, as one line and exit code 130."""
    try:
        yield
    except (UsageError, ValueError) as error:
        fail(str(error))
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr, flush=True)
        raise SystemExit(130) from None


def fail(message: str) -> NoReturn:
    """Print one line to stderr and exit with code 2."""
    print(f"error: {message}".replace("\n", " "), file=sys.stderr)
    raise SystemExit(2)


def positive_int(text: str) -> int:
    """argparse type: an integer >= 1."""
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"'{text}' is not an integer") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"must be at least 1 (got {value})")
    return value


def _float(text: str) -> float:
    try:
        return float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"'{text}' is not a number") from None


def nonnegative_float(text: str) -> float:
    """argparse type: a finite number >= 0."""
    if not math.isfinite(value := _float(text)) or value < 0:
        raise argparse.ArgumentTypeError(f"must be a finite number of 0 or more (got {text})")
    return value


def positive_float(text: str) -> float:
    """argparse type: a finite number > 0."""
    if not math.isfinite(value := _float(text)) or value <= 0:
        raise argparse.ArgumentTypeError(f"must be a finite number above 0 (got {text})")
    return value


def add_config_overrides(parser: argparse.ArgumentParser) -> None:
    """The one way every tool changes a task's config: dotted FIELD=VALUE overrides (hiercpg.overrides), and the
    engine sizes a warning may name as flags of their own (--nconmax, --njmax, --solver_iterations)."""
    parser.add_argument(
        "overrides",
        nargs="*",
        metavar="FIELD=VALUE",
        help="config overrides, e.g. sim.solver_iterations=2 terrain.courses.platform_columns=4 (train.py also "
        "takes train.* fields)",
    )
    parser.add_argument("--nconmax", type=positive_int, help="MuJoCo Warp contacts per world (sim.nconmax)")
    parser.add_argument("--njmax", type=positive_int, help="MuJoCo Warp constraint rows per world (sim.njmax)")
    parser.add_argument(
        "--solver_iterations",
        type=positive_int,
        help="cap on MuJoCo's constraint-solver iterations (sim.solver_iterations; default: the MJCF's 10)",
    )


def config_overrides(args: argparse.Namespace) -> list[str]:
    """The override items of add_config_overrides' flags, the engine flags first."""
    engine = [f"sim.{name}={getattr(args, name)}" for name in ("nconmax", "njmax", "solver_iterations")]
    return [item for item in engine if not item.endswith("=None")] + list(args.overrides)


def add_legged_gym_args(parser: argparse.ArgumentParser, training: bool = True) -> None:
    """legged_gym's flags: --task --num_envs --seed --max_iterations --resume --load_run --checkpoint ...
    (training=False: only those that playing a policy uses)."""
    parser.add_argument("--task", default="a1_spinal", help="registered task name")
    parser.add_argument("--num_envs", type=positive_int, help="parallel environments")
    parser.add_argument("--seed", type=int, help="random seed")
    if training:
        parser.add_argument(
            "--max_iterations", type=positive_int, help="PPO iterations (default: the task's; on --resume, those left)"
        )
        parser.add_argument("--resume", action="store_true", help="resume from a checkpoint of an earlier run")
    parser.add_argument("--load_run", help="run folder to resume/play from (default: the newest)")
    parser.add_argument("--checkpoint", help="model_<N>.pt number, or a path to a checkpoint file")
    parser.add_argument("--device", default=None, help="cpu, cuda or cuda:N (default: cuda if present)")
    parser.add_argument(
        "--headless",
        action="store_true",
        help="accepted for legged_gym compatibility; hiercpg never opens a window unless play.py --viewer",
    )
    if training:
        parser.add_argument("--run_name", default="", help="suffix of the run folder (a resumed run keeps its own)")
        parser.add_argument("--experiment_name", help="folder under logs/ (default: the task's)")


def first_line(error: BaseException, limit: int | None = 160) -> str:
    """The first line of an exception's message (shortened to `limit` characters), for one-line errors."""
    lines = str(error).strip().splitlines()
    return lines[0][:limit] if lines else ""


def read_json(path: Path, what: str) -> object:
    """A JSON file's content, or a UsageError naming `what` it should have been."""
    if not path.is_file():
        raise UsageError(f"{what} '{path}' does not exist")
    try:
        return json.loads(path.read_text())
    except json.JSONDecodeError as error:
        raise UsageError(f"{what} '{path}' is not valid JSON: {error}") from None


def print_row(row: dict, as_json: bool, text: str) -> None:
    """One result row: as a JSON object (--json) or as the given human-readable line."""
    print(json_line(row) if as_json else text, flush=True)


def json_line(row: dict) -> str:
    """A row as strict JSON: a figure that could not be measured (NaN, e.g. every robot fell) is null."""
    return json.dumps({k: None if isinstance(v, float) and v != v else v for k, v in row.items()}, allow_nan=False)
