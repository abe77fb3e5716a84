"""Sim-to-sim: run an exported controller in plain CPU MuJoCo (mujoco.mj_step, no warp physics).

    python -m hiercpg.sim2sim --policy <export folder> [--model resources/a1/a1.xml] [--duration 10]
                              [--vx 0.5 1.0 1.5 2.0] [--trials 1] [--json] [--video FILE]

The loop is the training loop: the policy at 1/(dt * decimation) Hz, and at every physics step the
CPG -> IK -> PD pipeline (the same Warp kernel, on warp's CPU device) whose torques are applied as
generalised forces (qfrc_applied). The model's own actuators are disabled, so an A1 MJCF that ships
position servos works too. --model takes any A1 MJCF whose joints carry Unitree's names
(FR_hip_joint, FR_thigh_joint, FR_calf_joint, FL_..., RR_..., RL_...) and whose feet are the sphere
geoms of the calf bodies; a floor plane is added if the model has none. Flat ground only.
Printed per speed as in hiercpg.eval: vx, mean_vx, abs_err, falls, num_envs (= trials).
"""

from __future__ import annotations

import math
from pathlib import Path

import mujoco
import numpy as np
import torch
import warp as wp
from tensordict import TensorDict

from hiercpg import A1_XML
from hiercpg.cli import ArgumentParser, fail, first_line, one_line_errors, positive_float, positive_int, print_row
from hiercpg.controller import ControllerSpec, CpgController, read_metadata
from hiercpg.cpg import JOINT_NAMES, LEG_NAMES
from hiercpg.cpg.actuation import CentralPatternGenerator, PdGains
from hiercpg.envs import observations
from hiercpg.envs.observations import ObservationLayout, ObsTerm
from hiercpg.envs.state import make_robot_state
from hiercpg.math import quat_from_euler
from hiercpg.perturb import PRESETS, Perturbation
from hiercpg.policies import PolicyHead
from hiercpg.rl.checkpoints import CheckpointError, load_tensors
from hiercpg.rl.config import TrainCfg
from hiercpg.rl.policy import make_actor


def load_controller(folder: Path) -> tuple[CpgController, ControllerSpec]:
    """The exported controller rebuilt from weights.pt (plain tensors) and its spec (metadata.json)."""
    spec = read_metadata(folder)
    weights = load_tensors(folder / "weights.pt")
    heads = spec.policy_heads()
    keys = [head.weights_key for head in heads]
    if not isinstance(weights, dict) or not set(keys) <= set(weights):
        raise CheckpointError(f"'{folder / 'weights.pt'}' lacks the actors of its heads ({', '.join(keys)})")
    train_cfg = TrainCfg(policy=spec.policy)

    def actor(head: PolicyHead) -> torch.nn.Module:
        obs = TensorDict({"obs": torch.zeros(1, head.num_obs)}, batch_size=[1])
        model = make_actor(obs, ["obs"], head.action_map.size, train_cfg)
        model.load_state_dict(weights[head.weights_key])
        return model.as_jit()

    controller = CpgController([(head, actor(head)) for head in heads])
    return controller.eval(), spec


class MujocoA1:
    """An A1 MJCF in CPU MuJoCo, read and driven in hiercpg's joint order (FR, FL, RR, RL)."""

    def __init__(self, xml: Path, physics_dt: float, perturbation: Perturbation | None = None) -> None:
        if not Path(xml).is_file():
            raise ValueError(f"model '{xml}' does not exist")
        try:
            spec = mujoco.MjSpec.from_file(str(xml))
        except Exception as error:  # MuJoCo's parser: "could not find decoder for resource", XML errors
            reason = first_line(error)
            raise ValueError(f"model '{xml}' is not a MuJoCo MJCF (.xml) file that MuJoCo can load: {reason}") from None
        self.model = self._compile_with_floor(spec)
        self.model.opt.timestep = physics_dt
        self.model.opt.disableflags |= mujoco.mjtDisableBit.mjDSBL_ACTUATION  # our PD torques only
        self.data = mujoco.MjData(self.model)
        m = self.model
        joints = []
        for name in JOINT_NAMES:
            jid = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, name)
            if jid < 0:
                raise ValueError(f"model '{xml}' has no joint named '{name}' (Unitree names are required)")
            joints.append(jid)
        free = [j for j in range(m.njnt) if m.jnt_type[j] == mujoco.mjtJoint.mjJNT_FREE]
        if len(free) != 1:
            raise ValueError(f"model '{xml}' must have exactly one free joint (the trunk)")
        self.trunk = int(m.jnt_bodyid[free[0]])
        self.base_qpos, self.base_qvel = int(m.jnt_qposadr[free[0]]), int(m.jnt_dofadr[free[0]])
        self.joint_qpos = np.array([m.jnt_qposadr[j] for j in joints])
        self.joint_dof = np.array([m.jnt_dofadr[j] for j in joints])
        self.feet = [self._foot_geom(f"{leg}_calf") for leg in LEG_NAMES]
        if perturbation is not None:
            perturbation.apply(self.model, self.joint_dof)

    @staticmethod
    def _compile_with_floor(spec: mujoco.MjSpec) -> mujoco.MjModel:
        model = spec.compile()
        if not np.any(model.geom_type == mujoco.mjtGeom.mjGEOM_PLANE):
            spec.worldbody.add_geom(type=mujoco.mjtGeom.mjGEOM_PLANE, size=[0, 0, 0.05], friction=[1.0, 0.005, 1e-4])
            model = spec.compile()
        return model

    def _foot_geom(self, calf_body: str) -> int:
        body = mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_BODY, calf_body)
        spheres = [
            g
            for g in range(self.model.ngeom)
            if self.model.geom_bodyid[g] == body and self.model.geom_type[g] == mujoco.mjtGeom.mjGEOM_SPHERE
        ]
        if body < 0 or not spheres:
            raise ValueError(f"the model needs a body '{calf_body}' with a sphere foot geom")
        return spheres[0]

    def reset(self, base_height: float, joint_pos: np.ndarray, yaw: float = 0.0) -> None:
        mujoco.mj_resetData(self.model, self.data)
        q = self.data.qpos
        q[self.base_qpos : self.base_qpos + 3] = [0.0, 0.0, base_height]
        q[self.base_qpos + 3 : self.base_qpos + 7] = quat_from_euler(*torch.tensor([0.0, 0.0, yaw])).numpy()
        q[self.joint_qpos] = joint_pos
        mujoco.mj_forward(self.model, self.data)

    def qpos(self) -> np.ndarray:
        """(19,) base position, quaternion (wxyz), joints in hiercpg order."""
        q = self.data.qpos
        return np.concatenate([q[self.base_qpos : self.base_qpos + 7], q[self.joint_qpos]])

    def qvel(self) -> np.ndarray:
        """(18,) base linear velocity (world), angular velocity (body), joints."""
        v = self.data.qvel
        return np.concatenate([v[self.base_qvel : self.base_qvel + 6], v[self.joint_dof]])

    def apply_torques(self, tau: np.ndarray) -> None:
        self.data.qfrc_applied[:] = 0.0
        self.data.qfrc_applied[self.joint_dof] = tau

    def contact_forces(self) -> tuple[np.ndarray, bool]:
        """Net contact force on each foot (4, 3), world frame, and whether the trunk touches anything."""
        forces = np.zeros((4, 3))
        trunk = False
        wrench = np.zeros(6)
        for i in range(self.data.ncon):
            contact = self.data.contact[i]
            bodies = (self.model.geom_bodyid[contact.geom1], self.model.geom_bodyid[contact.geom2])
            trunk |= self.trunk in bodies
            for leg, foot in enumerate(self.feet):
                if foot in (contact.geom1, contact.geom2):
                    mujoco.mj_contactForce(self.model, self.data, i, wrench)
                    force_w = contact.frame.reshape(3, 3).T @ wrench[:3]  # force on geom2, world frame
                    forces[leg] += force_w if foot == contact.geom2 else -force_w
        return forces, trunk


def run_speed(
    controller: CpgController,
    spec: ControllerSpec,
    robot: MujocoA1,
    vx: float,
    duration: float,
    warmup: float,
    trials: int,
    recorder=None,
    pd: PdGains | None = None,
) -> dict:
    """Run `trials` episodes at one commanded speed; same figures as hiercpg.eval (pd: other gains than the
    spec's, for perturbed robots)."""
    dt = spec.policy_dt
    gains = pd or spec.pd
    cpg = CentralPatternGenerator(1, spec.cpg, gains, spec.physics_dt, spec.decimation, "cpu", spec.leg_geometry)
    terms = _terms(spec)
    default_joint_pos = torch.tensor(spec.default_joint_pos)
    qpos_wp = wp.zeros((1, 19), dtype=float, device="cpu")
    qvel_wp = wp.zeros((1, 18), dtype=float, device="cpu")
    ctrl_wp = wp.zeros((1, 12), dtype=float, device="cpu")
    velocities, falls = [], 0
    for trial in range(trials):
        robot.reset(spec.base_height, default_joint_pos.numpy(), yaw=0.05 * trial)
        cpg.reset_masked(torch.ones(1, dtype=torch.bool))
        actions = {head.name: torch.zeros(1, head.action_map.size) for head in controller.heads}
        heading = torch.tensor([0.05 * trial])
        last_pos = torch.tensor(robot.qpos()[None, :3], dtype=torch.float32)
        progress, fell = 0.0, False
        for step in range(round(duration / dt)):
            forces, trunk = robot.contact_forces()
            state = make_robot_state(
                torch.tensor(robot.qpos()[None], dtype=torch.float32),
                torch.tensor(robot.qvel()[None], dtype=torch.float32),
                foot_forces_w=torch.tensor(forces[None], dtype=torch.float32),
                trunk_contact=torch.tensor([trunk]),
                cpg=cpg,
                commands=torch.tensor([[vx, 0.0, 0.0]]),
                spinal_action=actions["spinal"],
                descending_action=actions.get("descending", torch.zeros(1, 8)),
                heading_target=heading,
                last_base_pos_w=last_pos,
                default_joint_pos=default_joint_pos,
                height_map=torch.zeros(1, spec.num_height_points),  # flat ground
                contact_threshold=spec.contact_force_threshold,
                dt=dt,
            )
            if step > 0 and step > round(warmup / dt):
                progress += state.base_displacement_b[0, 0].item()
            if bool(spec.terminations.fallen(state, torch.zeros(1))[0]):  # the env's own rule, flat ground
                fell = True
                break
            last_pos = state.base_pos_w.clone()
            obs = ObservationLayout(terms, state).compute(state).clamp(-spec.observation_clip, spec.observation_clip)
            with torch.inference_mode():
                commands, unit_actions = controller(obs)
            cpg.set_inputs(controller.cpg_inputs(commands))
            actions = controller.by_head(unit_actions)
            cpg.begin_policy_step()
            for _ in range(spec.decimation):
                qpos_wp.numpy()[0] = robot.qpos()
                qvel_wp.numpy()[0] = robot.qvel()
                cpg.substep(qpos_wp, qvel_wp, ctrl_wp)
                robot.apply_torques(ctrl_wp.numpy()[0])
                mujoco.mj_step(robot.model, robot.data)
            if recorder is not None:
                recorder.capture(robot.data, step)
        falls += fell
        if not fell:
            velocities.append(progress / (duration - warmup - dt))
    mean_vx = float(np.mean(velocities)) if velocities else math.nan
    abs_err = float(np.mean(np.abs(np.array(velocities) - vx))) if velocities else math.nan
    return {"vx": vx, "mean_vx": round(mean_vx, 4), "abs_err": round(abs_err, 4), "falls": falls, "num_envs": trials}


def _terms(spec: ControllerSpec) -> list:
    """The env's own observation terms for the spec's layout (so sim2sim computes what the env computes)."""
    terms = []
    for entry in spec.observation:
        function = getattr(observations, entry.function, None)
        if entry.function.startswith("_") or not callable(function):
            raise ValueError(f"observation term '{entry.name}': {observations.__name__} has no '{entry.function}'")
        terms.append(ObsTerm(entry.name, function, entry.scale, entry.noise, entry.group))
    return terms


def main(argv: list[str] | None = None) -> list[dict]:
    """Print one line (or JSON object) per speed; returns the rows."""
    parser = ArgumentParser(prog="python -m hiercpg.sim2sim", description=__doc__)
    parser.add_argument("--policy", required=True, type=Path, help="export folder written by hiercpg.export")
    parser.add_argument("--model", type=Path, default=A1_XML, help="A1 MJCF with Unitree joint names")
    parser.add_argument("--duration", type=positive_float, default=10.0, help="seconds per trial")
    parser.add_argument("--warmup", type=float, default=2.0, help="seconds before velocity is measured")
    parser.add_argument("--vx", type=float, nargs="+", default=[0.5, 1.0, 1.5, 2.0], help="commanded speeds [m/s]")
    parser.add_argument("--trials", type=positive_int, default=1, help="episodes per speed")
    parser.add_argument("--json", action="store_true", help="one JSON object per row")
    parser.add_argument("--video", type=Path, help="write an mp4 of the first speed")
    parser.add_argument(
        "--perturb",
        nargs="+",
        choices=list(PRESETS),
        default=["nominal"],
        help="robot presets to run (hiercpg.perturb: masses, friction, damping/armature, PD gains)",
    )
    args = parser.parse_args(argv)
    if not 0 <= args.warmup < args.duration:
        fail(f"--warmup ({args.warmup}) must be in [0, --duration ({args.duration}))")
    with one_line_errors():
        controller, spec = load_controller(args.policy)
        robots = {name: MujocoA1(args.model, spec.physics_dt, PRESETS[name]) for name in args.perturb}
    rows = []
    for name, robot in robots.items():
        for index, vx in enumerate(args.vx):
            recorder = None
            if args.video is not None and index == 0 and not rows:
                from hiercpg.video import MjDataRecorder

                policy_hz = 1.0 / spec.policy_dt
                recorder = MjDataRecorder(args.video, robot.model, fps=50, every=round(policy_hz / 50))
            gains = PRESETS[name].gains(spec.pd)
            row = run_speed(controller, spec, robot, vx, args.duration, args.warmup, args.trials, recorder, gains)
            if recorder is not None:
                recorder.close()
            row = {"perturb": name, **row} if args.perturb != ["nominal"] else row
            rows.append(row)
            print_row(
                row,
                args.json,
                f"{name:9s} vx={vx:.2f} m/s  mean_vx={row['mean_vx']:.3f}  |v-v_cmd|={row['abs_err']:.3f}  "
                f"falls={row['falls']}/{row['num_envs']}",
            )
    return rows


if __name__ == "__main__":
    main()
