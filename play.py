"""Run a trained policy: python play.py --task a1_spinal --checkpoint PATH [--num_envs 16 --duration 10 --vx 1.0].

--course FILE (a1_descending*) puts every robot on that course (e.g. resources/courses/paper_course.json).

--checkpoint takes a file (a training checkpoint or an exported actor), or with --load_run a model
number in logs/<task>/<run>/. Without either, the task's committed policy in resources/policies/ is used.
--export also writes the controller (TorchScript, ONNX, weights, metadata) to <run folder>/exported/;
--video records up to four robots, each followed by its own camera, to an mp4 (default: <run folder>/videos/).
For a policy outside logs/ (the committed ones), both go to a fresh logs/<task>/exported|videos/<date>_<time>/.
"""

from __future__ import annotations

import os
import time
from pathlib import Path

from hiercpg import LOGS_DIR, committed_policy
from hiercpg.cli import ArgumentParser, UsageError, add_legged_gym_args, one_line_errors, positive_float
from hiercpg.rl.checkpoints import checkpoint_from_flags


def main(argv: list[str] | None = None) -> dict:
    """Play the policy; returns the final statistics."""
    parser = ArgumentParser(prog="play.py", description=__doc__)
    add_legged_gym_args(parser, training=False)
    parser.add_argument("--duration", type=positive_float, default=10.0, help="seconds to run")
    parser.add_argument("--vx", type=float, default=1.0, help="commanded forward speed [m/s]")
    parser.add_argument("--export", action="store_true", help="also export the controller (see hiercpg.export)")
    parser.add_argument(
        "--course", type=Path, help="hierarchical tasks: walk this course file (JSON segments) instead of the tiles"
    )
    parser.add_argument("--terrain", help="curriculum tasks: put every robot on this terrain type (e.g. stairs_up)")
    parser.add_argument("--level", type=int, default=5, help="with --terrain: the difficulty level (0-9)")
    parser.add_argument(
        "--viewer",
        action="store_true",
        help="watch robot 0 in MuJoCo's viewer (needs a display); up/down arrows change the commanded speed",
    )
    parser.add_argument(
        "--video",
        nargs="?",
        const="",
        default=None,
        metavar="FILE",
        help="record up to 4 robots to an mp4 (default: <run folder>/videos/play_*.mp4)",
    )
    parser.set_defaults(num_envs=16)
    args = parser.parse_args(argv)
    with one_line_errors():
        return _play(args)


def resolve_policy_path(task: str, load_run: str | None, checkpoint: str | None) -> Path:
    """A checkpoint file from the flags (a path, or run + model number, or the committed policy)."""
    if load_run or checkpoint:
        return checkpoint_from_flags(LOGS_DIR / task, load_run, checkpoint)
    committed = committed_policy(task)
    if not committed.is_file():
        raise UsageError(
            f"no --checkpoint given and task '{task}' has no committed policy yet ({committed}): pass --checkpoint, "
            f"or train one with python train.py --task {task}"
        )
    return committed


def _play(args) -> dict:
    from hiercpg.eval import eval_env_cfg, task_policy
    from hiercpg.rl.policy import act
    from hiercpg.sim import resolve_device
    from hiercpg.tasks import get_task

    task = get_task(args.task)
    if args.video is not None:
        from hiercpg.video import require_video_support

        require_video_support()
    path = resolve_policy_path(task.name, args.load_run, args.checkpoint)
    device = resolve_device(args.device)
    if args.seed is not None:
        import torch

        torch.manual_seed(args.seed)
    base = task.make_env_cfg()
    if args.course is not None:
        import dataclasses

        from hiercpg.terrain import CurriculumTerrainCfg, load_course

        if not task.hierarchical:
            raise UsageError(f"--course needs a hierarchical task with a height map, not '{task.name}'")
        base = dataclasses.replace(base, terrain=CurriculumTerrainCfg.on_course(load_course(args.course)[0]))
    if args.viewer and not (os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")):
        raise UsageError("--viewer needs a display (DISPLAY is not set); --video records a clip headless")
    if args.terrain is not None:
        from hiercpg.terrain import CurriculumTerrainCfg

        if not isinstance(base.terrain, CurriculumTerrainCfg) or args.course is not None:
            raise UsageError(f"--terrain needs a curriculum task (a1_descending*) without --course, not '{task.name}'")
    env = task.make_env(eval_env_cfg(base, args.num_envs, args.vx, args.duration), device)
    if args.terrain is not None:
        env.terrain.pin(args.terrain, args.level)
        env.restart_all()
    actor = task_policy(task, env, str(path), device)
    print(f"play: {task.name} from {path} on {device}, {env.num_envs} robots at vx={args.vx} m/s", flush=True)
    if args.export:
        from hiercpg.export import export

        export(task.name, path)
    if args.video is not None:
        from hiercpg.rl.runner import output_dir
        from hiercpg.video import EnvRecorder

        folder = Path(args.video).parent if args.video else output_dir(path, task.name, "videos")
        name = Path(args.video).stem if args.video else "play"
        env.recorder = EnvRecorder(env, folder, length_steps=round(args.duration / env.dt), name=name)
    viewer = _Viewer(env, args.vx) if args.viewer else None
    obs = env.get_observations()
    falls = 0
    steps_per_second = round(1.0 / env.dt)
    for step in range(round(args.duration / env.dt)):
        if viewer is not None:
            if not viewer.show(env):
                break
            args.vx = viewer.vx
        obs, _, dones, extras = env.step(act(actor, obs))
        falls += int((dones & ~extras["time_outs"]).sum())
        if (step + 1) % steps_per_second == 0:
            vx = env.state.base_lin_vel_b[:, 0].mean().item()
            print(f"t={(step + 1) * env.dt:5.1f} s  vx_cmd={args.vx:.2f}  vx={vx:.3f} m/s  falls={falls}", flush=True)
    if env.recorder is not None:
        env.recorder.close()
    result = {"falls": falls, "vx": env.state.base_lin_vel_b[:, 0].mean().item()}
    print(
        f"play: done: {env.num_envs} robots for {args.duration:g} s at vx_cmd={args.vx:.2f} m/s; "
        f"final mean vx={result['vx']:.3f} m/s; falls={falls}",
        flush=True,
    )
    return result


class _Viewer:
    """MuJoCo's passive viewer on a CPU copy of robot 0, paced to real time; arrows steer the command."""

    def __init__(self, env, vx: float) -> None:
        import mujoco
        import mujoco.viewer

        from hiercpg.video import EnvRecorder

        self.vx, self.dt = vx, env.dt
        self.copy = EnvRecorder(env, Path("."), robots=1)  # only its state copy is used: nothing is written
        self.handle = mujoco.viewer.launch_passive(self.copy.model, self.copy.datas[0], key_callback=self._key)
        self.last = time.monotonic()
        print("play: viewer open: up/down arrows change the commanded speed by 0.1 m/s", flush=True)

    def _key(self, keycode: int) -> None:
        step = {265: 0.1, 264: -0.1}.get(keycode, 0.0)  # GLFW's up and down arrows
        self.vx = round(min(max(self.vx + step, 0.0), 2.5), 2)

    def show(self, env) -> bool:
        """Command, copy, draw and wait out the policy step; False once the window was closed."""
        if not self.handle.is_running():
            return False
        env.commands[:, 0] = self.vx
        self.copy.copy_state(env)
        self.handle.sync()
        time.sleep(max(0.0, self.dt - (time.monotonic() - self.last)))
        self.last = time.monotonic()
        return True


if __name__ == "__main__":
    main()
