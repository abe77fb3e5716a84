"""Export a trained controller for deployment and sim-to-sim.

    python -m hiercpg.export --task a1_spinal --checkpoint logs/a1_spinal/<run>/model_<N>.pt [--out_dir DIR]
    python -m hiercpg.export --task a1_descending --checkpoint <descending model> [--spinal_checkpoint FILE]

writes to DIR (default: <run folder>/exported/ for a checkpoint under logs/, else a fresh
logs/<task>/exported/<date>_<time>/):
  controller.pt    TorchScript of CpgController: obs -> (cpg_commands, actions); for a1_descending the
                   whole hierarchy (spinal + descending) in one call
  controller.onnx  the same in ONNX (input "obs", outputs "cpg_commands", "actions")
  weights.pt       the actors' plain tensors (what hiercpg.sim2sim loads: no code runs on load)
  metadata.json    observation layout and scales, action ranges, joint order, PD gains, dt, substeps
--actor_out FILE also writes the small actor-only file that play, eval and phase 2 take; --critic_out FILE
the critic of a training checkpoint (and its curriculum's levels, on curriculum tasks), so that a later run
can go on from both files (train.py --actor_checkpoint ... --critic_checkpoint ... --curriculum_checkpoint
<critic file>) once the run folder is gone. Both flags may name one file: a policy file a run can go on from.
"""

from __future__ import annotations

import dataclasses
import logging
import warnings
from pathlib import Path

import torch

from hiercpg.cli import ArgumentParser, UsageError, one_line_errors
from hiercpg.controller import ControllerSpec, CpgController, ObservationEntry, write_metadata
from hiercpg.envs import observations
from hiercpg.policies import PolicyHead
from hiercpg.rl.checkpoints import critic_state, load_tensors, save_atomic


def main(argv: list[str] | None = None) -> Path:
    """Export; returns the output folder."""
    parser = ArgumentParser(prog="python -m hiercpg.export", description=__doc__)
    parser.add_argument("--task", default="a1_spinal")
    parser.add_argument("--checkpoint", required=True, help="training checkpoint or actor file of the task")
    parser.add_argument("--spinal_checkpoint", help="a1_descending: the spinal actor it was trained with")
    parser.add_argument("--out_dir", type=Path)
    parser.add_argument("--actor_out", type=Path, help="also write the actor-only .pt file here")
    parser.add_argument(
        "--critic_out",
        type=Path,
        help="also write the training checkpoint's critic (and curriculum levels) here; may be the --actor_out file",
    )
    args = parser.parse_args(argv)
    with one_line_errors():
        path = Path(args.checkpoint)
        return export(args.task, path, args.out_dir, args.actor_out, args.spinal_checkpoint, args.critic_out)


def export(
    task_name: str,
    checkpoint: Path,
    out_dir: Path | None = None,
    actor_out: Path | None = None,
    spinal_checkpoint: str | None = None,
    critic_out: Path | None = None,
) -> Path:
    """Write controller.pt, controller.onnx, weights.pt and metadata.json; returns the folder."""
    from hiercpg.eval import task_policy
    from hiercpg.rl.policy import actor_record
    from hiercpg.rl.runner import output_dir, training_record
    from hiercpg.sim import resolve_device
    from hiercpg.tasks import get_task

    task = get_task(task_name)
    critic = critic_state(checkpoint) if critic_out is not None else None  # refused before anything is written
    device = resolve_device("cpu")
    cfg = dataclasses.replace(task.make_env_cfg(), num_envs=1)
    if spinal_checkpoint:
        if not task.hierarchical:
            raise UsageError(f"--spinal_checkpoint applies to hierarchical tasks, not to task '{task.name}'")
        cfg = dataclasses.replace(cfg, spinal_checkpoint=spinal_checkpoint)
    env = task.make_env(cfg, device)
    actor = task_policy(task, env, str(checkpoint), device)
    actors = task.actors_by_head(env, actor)
    controller = CpgController([(head, actors[head.name].as_jit()) for head in env.heads]).eval()

    out_dir = out_dir or output_dir(checkpoint, task.name, "exported")
    out_dir.mkdir(parents=True, exist_ok=True)
    torch.jit.script(controller).save(str(out_dir / "controller.pt"))
    _export_onnx(controller, env.num_obs, out_dir / "controller.onnx")
    weights = {head.weights_key: _cpu_state(actors[head.name]) for head in env.heads}
    save_atomic(weights, out_dir / "weights.pt")
    write_metadata(out_dir / "metadata.json", controller_spec(task.name, env, task.make_train_cfg().with_plain_actor()))
    actor_file = None
    if actor_out is not None:
        actor_out.parent.mkdir(parents=True, exist_ok=True)
        contract, training = env.policy_contract(), training_record(Path(checkpoint))
        actor_file = actor_record(actor, task.name, env.num_obs, env.num_actions, contract, training)
        save_atomic(actor_file, actor_out)
    if critic_out is not None:
        critic_out.parent.mkdir(parents=True, exist_ok=True)
        saved = {"critic_state_dict": critic, "infos": {"task": task.name, "source": str(checkpoint)}}
        env_state = load_tensors(checkpoint, "cpu").get("env_state")
        if env_state:  # the curriculum's levels, for train.py --curriculum_checkpoint
            saved["env_state"] = env_state
        if actor_file is not None and critic_out.resolve() == actor_out.resolve():
            saved = {**saved, **actor_file}  # one file: the actor's infos, its critic, levels
        save_atomic(saved, critic_out)
    print(f"export: {checkpoint} -> {out_dir} (controller.pt, controller.onnx, weights.pt, metadata.json)")
    return out_dir


def describe_outputs(heads: tuple[PolicyHead, ...]) -> str:
    """metadata.json's one-line account of the controller's outputs."""
    blocks = [f"{b.name} (4){f' [{b.unit}]' if b.unit else ''}" for head in heads for b in head.action_map.blocks]
    return f"cpg_commands: {', '.join(blocks)}; actions: the same in [-1, 1]; legs FR, FL, RR, RL"


def _cpu_state(module: torch.nn.Module) -> dict:
    return {k: v.detach().cpu().clone() for k, v in module.state_dict().items()}


def _export_onnx(controller: CpgController, num_obs: int, path: Path) -> None:
    # Batch 1, as a robot runs it; weights embedded in the one file. The exporter's notes about torchvision
    # ops (not used here) and a pytree deprecation inside torch say nothing about this model: keep them quiet.
    registration = logging.getLogger("torch.onnx._internal.exporter._registration")
    level = registration.level
    registration.setLevel(logging.ERROR)
    try:
        with warnings.catch_warnings():
            warnings.filterwarnings("ignore", message=".*LeafSpec.*", category=FutureWarning)
            torch.onnx.export(
                controller,
                (torch.zeros(1, num_obs),),
                str(path),
                input_names=["obs"],
                output_names=["cpg_commands", "actions"],
                external_data=False,
                dynamo=True,
                verbose=False,
            )
    finally:
        registration.setLevel(level)


def controller_spec(task: str, env, train_cfg) -> ControllerSpec:
    """The deployment contract of the env's controller (metadata.json)."""
    cfg = env.cfg
    layout = env.obs_layout
    foreign = [t.name for t in layout.terms if t.function.__module__ != observations.__name__]
    if foreign:  # sim2sim rebuilds the observation from the functions' names
        raise UsageError(f"observation term(s) {', '.join(foreign)} are not functions of {observations.__name__}")
    observation = tuple(
        ObservationEntry(t.name, width, t.scale, t.noise, t.group, t.function.__name__)
        for t in layout.terms
        for width in [layout.slices[t.name].stop - layout.slices[t.name].start]
    )
    model = env.sim.mj_model
    return ControllerSpec(
        task=task,
        num_obs=env.num_obs,
        observation=observation,
        observation_clip=cfg.observations.clip,
        outputs=describe_outputs(env.heads),
        heads=tuple(head.describe() for head in env.heads),
        cpg=cfg.cpg,
        pd=cfg.pd,
        leg_geometry=env.cpg.legs,
        physics_dt=cfg.physics_dt,
        decimation=cfg.decimation,
        joint_names=tuple(model.joint(i).name for i in range(1, model.njnt)),
        default_joint_pos=tuple(env.default_joint_pos.tolist()),
        base_height=cfg.init_state.base_height,
        contact_force_threshold=cfg.rewards.contact_force_threshold,
        terminations=cfg.terminations,
        height_scan=cfg.height_scan,
        policy=train_cfg.policy,
    )


if __name__ == "__main__":
    main()
