"""Export a trained actor: the small actor-only file (weights + observation normaliser), and optionally
TorchScript and ONNX.

    python -m hiercpg.export --task a1_spinal --checkpoint logs/a1_spinal/<run>/model_<N>.pt \\
        --out resources/policies/a1_spinal.pt [--jit DIR] [--onnx DIR]
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

from hiercpg.cli import ArgumentParser, UsageError, fail
from hiercpg.rl.checkpoints import CheckpointError


def main(argv: list[str] | None = None) -> Path:
    """Write the actor file; returns its path."""
    parser = ArgumentParser(prog="python -m hiercpg.export", description=__doc__)
    parser.add_argument("--task", default="a1_spinal")
    parser.add_argument("--checkpoint", required=True)
    parser.add_argument("--out", required=True, help="actor-only .pt file to write")
    parser.add_argument("--device", default="cpu")
    args = parser.parse_args(argv)
    try:
        return _export(args)
    except (UsageError, CheckpointError, ValueError) as error:
        fail(str(error))


def _export(args) -> Path:
    from hiercpg.eval import task_policy
    from hiercpg.registry import get_task
    from hiercpg.rl.policy import save_actor
    from hiercpg.sim import resolve_device

    task = get_task(args.task)
    device = resolve_device(args.device)
    env = task.env_class(dataclasses.replace(task.make_env_cfg(), num_envs=1), device)
    actor = task_policy(task, env, args.checkpoint, device)
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    save_actor(actor, out, task.name, env.num_obs, env.num_actions)
    print(f"export: {args.checkpoint} -> {out} ({out.stat().st_size / 1e6:.1f} MB)", flush=True)
    return out


if __name__ == "__main__":
    main()
