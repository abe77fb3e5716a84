"""The base legged environment: rsl_rl's VecEnv over a batched MuJoCo Warp simulation.

One policy step reads top to bottom in `step`: apply the action, replay the captured decimation loop
(CPG -> IK -> PD -> mujoco_warp.step, 10 times), refresh the RobotState, then terminations, rewards,
resets and observations. Tasks change behaviour through their EnvCfg, and phase 2 overrides the
action path (`_apply_actions`) and the observation groups.
"""

from __future__ import annotations

import dataclasses
import math
from typing import NamedTuple

import mujoco
import torch
from rsl_rl.env import VecEnv
from tensordict import TensorDict

from hiercpg.cpg import LEG_NAMES, LEG_SIDES, inverse_kinematics
from hiercpg.cpg.actuation import CentralPatternGenerator
from hiercpg.envs.config import EnvCfg
from hiercpg.envs.delays import ObservationDelays
from hiercpg.envs.kernels import RESET_NOISE_COLUMNS, reset_noise_scale, reset_pose
from hiercpg.envs.observations import ObservationLayout
from hiercpg.envs.randomization import DomainRandomizer
from hiercpg.envs.rewards import RewardParams, RewardTable
from hiercpg.envs.robot import build_model, check_joint_order, foot_sensor_columns
from hiercpg.envs.state import RobotState, make_robot_state
from hiercpg.envs.termination_log import termination_shares, vx_bands
from hiercpg.log import warn
from hiercpg.policies import ActionMap, PolicyHead, policy_contract, rhythm_blocks
from hiercpg.sim import Simulation, TorchGraph
from hiercpg.terrain import Terrain

KERNEL_MODULES = ("hiercpg.cpg", "hiercpg.cpg.actuation", "hiercpg.envs.kernels", "hiercpg.terrain.kernels")
"""The warp modules one env step launches besides MuJoCo Warp's, compiled ahead in parallel with them."""


class StepOutputs(NamedTuple):
    """What the post-physics block hands on (static tensors when it is replayed as a graph)."""

    rewards: torch.Tensor
    dones: torch.Tensor
    time_outs: torch.Tensor
    log_names: tuple[str, ...]
    log_values: torch.Tensor
    """(len(log_names),) episode, curriculum and simulation statistics of this step."""
    episodes_ended: torch.Tensor
    """() how many episodes ended this step: the weight of the step's Episode_* means."""
    fall_causes: torch.Tensor
    """(N, 3) bool: TerminationCfg.fall_causes of this step, those that do not end an episode included."""


class LeggedEnv(VecEnv):
    """A1 with a CPG spinal controller; actions are the spinal CPG parameters (mu, nu) of 4 legs."""

    num_actions = 8

    def __init__(self, cfg: EnvCfg, device: str) -> None:
        if cfg.num_envs < 1:
            raise ValueError(f"num_envs must be at least 1 (got {cfg.num_envs})")
        if not cfg.observations.terms or not cfg.rewards.terms:
            raise ValueError("the env config lists no observation or reward terms (the tasks in hiercpg/tasks do)")
        self.cfg = cfg
        self.device = device
        self.num_envs = cfg.num_envs
        self.dt = cfg.physics_dt * cfg.decimation
        self.max_episode_length = math.ceil(cfg.episode_length_s / self.dt)
        self._resample_interval = max(1, round(cfg.commands.resampling_time_s / self.dt))

        self.terrain = self._make_terrain()
        self.sim = Simulation(self._build_model(), self.num_envs, device, cfg.sim, KERNEL_MODULES)
        check_joint_order(self.sim.mj_model)
        self.terrain.bind(self.sim.mj_model, self.sim.geom_xpos, self.sim.per_world_model_fields)
        # The substep length is the compiled model's own timestep: the CPG and the physics cannot disagree.
        physics_dt = self.sim.mj_model.opt.timestep
        self.cpg = CentralPatternGenerator(self.num_envs, cfg.cpg, cfg.pd, physics_dt, cfg.decimation, device)
        rhythm = rhythm_blocks(cfg.cpg.amplitude_range, cfg.cpg.frequency_range_hz)
        self.spinal_map = ActionMap(rhythm, cfg.action_scale).to(device)
        self.default_joint_pos = self._nominal_joint_pos()
        self._foot_sensor_cols = foot_sensor_columns(self.sim.sensor_slice)
        self._trunk_contact_col = self.sim.sensor_slice("trunk_contact").start
        self._foot_sites = torch.tensor([self.sim.mj_model.site(f"{leg}_foot").id for leg in LEG_NAMES], device=device)

        n = self.num_envs
        self.episode_length_buf = torch.zeros(n, dtype=torch.long, device=device)
        self.steps_run = torch.zeros_like(self.episode_length_buf)  # rsl_rl may start the buffer at random lengths
        self.commands = torch.zeros(n, 3, device=device)
        self.spinal_action = torch.zeros(n, 8, device=device)
        self.descending_action = torch.zeros(n, 8, device=device)
        self.heading_target = torch.zeros(n, device=device)
        self.last_base_pos_w = torch.zeros(n, 3, device=device)
        self.episode_start_xy = torch.zeros(n, 2, device=device)
        rewards = cfg.rewards
        self.rewards = RewardTable(rewards.terms, rewards.params, rewards.only_positive_rewards, self.dt, n, device)
        self.extras: dict = {}
        commands = cfg.commands
        ranges = torch.tensor([commands.vx_range, commands.vy_range, commands.yaw_rate_range], device=device)
        self._command_low, self._command_span = ranges[:, 0], ranges[:, 1] - ranges[:, 0]
        self._vx_bands = vx_bands(commands.vx_range)
        self._overflow_seen = torch.zeros((), dtype=torch.int32, device=device)  # overflow bits since the last poll
        self._overflow_poll_steps = max(1, round(1.0 / self.dt))
        self.total_steps = 0
        self.recorder = None  # optional hiercpg.video.EnvRecorder, called after every step
        self.episode_counts = torch.zeros(2, device=device)  # episodes ended and falls since construction
        self._scan_points_b = None
        self._no_scan = torch.zeros(n, 0, device=device)
        if cfg.height_scan is not None:
            grid = torch.cartesian_prod(torch.tensor(cfg.height_scan.x), torch.tensor(cfg.height_scan.y))
            self._scan_points_b = grid.to(device)  # (P, 2), x-major

        self._reset_noise_scale = reset_noise_scale(cfg.init_state, device)
        self.randomizer = DomainRandomizer(cfg.randomization, self.sim, self.cpg, self.dt)
        self.sim.set_substeps(
            lambda: self.cpg.substep(self.sim.data.qpos, self.sim.data.qvel, self.sim.data.ctrl), cfg.decimation
        )
        capture = self.sim.wp_device.is_cuda and cfg.sim.capture_env_step
        fused = cfg.sim.compiles_on(device)
        self._pre_physics_graph = TorchGraph(self._pre_physics, capture, fused)
        self._post_physics_graph = TorchGraph(self._post_physics, capture, fused)
        self._post_reset_graph = TorchGraph(self._post_reset, capture, fused)
        self._actions = torch.zeros(n, self.num_actions, device=device)
        self._reset_masked(torch.ones(n, dtype=torch.bool, device=device), update_curriculum=False)
        self.state = self._refresh_state()
        self.obs_layout = ObservationLayout(cfg.observations.terms, self.state)
        self.num_obs = self.obs_layout.size
        self.delays = ObservationDelays.from_cfg(cfg.delay, self.obs_layout, n, device)
        self._obs = self._compute_observations(torch.ones(n, dtype=torch.bool, device=device))
        """Persistent observation buffers, updated in place every step (the spinal actor reads them)."""
        self.heads = self.policy_heads()
        self._head_actions = {"spinal": self.spinal_action, "descending": self.descending_action}

    # ----------------------------------------------------------------------------------------- setup
    def _make_terrain(self) -> Terrain:
        return self.cfg.terrain.make(self.num_envs, self.device)

    def _build_model(self) -> mujoco.MjModel:
        return build_model(self.cfg, self.terrain)

    def _nominal_joint_pos(self) -> torch.Tensor:
        """Joint angles that put every foot at (0, side * l1, -h) in its hip frame (r = 1, theta = 0)."""
        params = self.cpg.params
        feet = torch.tensor([[[0.0, side * params.hip_offset, -params.body_height] for side in LEG_SIDES]])
        return inverse_kinematics(feet.to(self.device), params).reshape(12)

    # ------------------------------------------------------------------------------------ VecEnv API
    def get_observations(self) -> TensorDict:
        """Current observation groups: 'policy' (noisy) and 'critic' (noise-free); a copy the caller may keep."""
        return self._obs.clone()

    def step(self, actions: torch.Tensor) -> tuple[TensorDict, torch.Tensor, torch.Tensor, dict]:
        """Advance one policy step (decimation physics steps).

        The step never waits for the GPU: the CPU queues the next step while the GPU still runs this
        one. The torch work before and after the physics runs as three blocks, each replayed as one CUDA
        graph when cfg.sim.capture_env_step is on (and compiled with cfg.sim.compile_env_step); the
        physics and the resets are MuJoCo Warp's own graphs. extras["log"] holds device tensors: the
        Episode_* entries are means over the extras["episodes_ended"] episodes that ended this step.
        """
        self._actions.copy_(actions)
        self._pre_physics_graph()
        self.sim.step()
        self.state, out = self._post_physics_graph()
        self._step_out = out  # what _post_reset reads (the same tensors at every replay)
        self.sim.reset(out.dones)
        self.state = self._post_reset_graph()
        self.total_steps += 1
        if self.total_steps % self._overflow_poll_steps == 0:
            self.poll_overflow()
        log = dict(zip(out.log_names, out.log_values.clone().unbind(), strict=True))  # the next replay rewrites them
        self.extras = {
            "time_outs": out.time_outs.clone(),
            "log": log,
            "episodes_ended": out.episodes_ended.clone(),
            "fall_causes": out.fall_causes.clone(),
        }
        if self.recorder is not None:
            self.recorder.after_step(self)
        return self._obs.clone(), out.rewards.clone(), out.dones.clone(), self.extras

    def _pre_physics(self) -> None:
        """Actions into the CPG, box pool under the robots."""
        self._apply_actions(self._actions)
        self.cpg.begin_policy_step()
        self.terrain.place_boxes(self.sim.qpos[:, 0:3])

    def _post_physics(self) -> tuple[RobotState, StepOutputs]:
        """State, terminations, rewards and episode statistics; curriculum and courses of the envs done."""
        self.episode_length_buf += 1
        self.steps_run += 1
        self.state = self._refresh_state(scan=False)  # the scan is taken once, after the resets
        nonfinite, overflow = self.sim.invalid_worlds()
        self._overflow_seen.bitwise_or_(self.sim.overflow_bits())  # before the resets clear them
        invalid = nonfinite | overflow
        causes = self.cfg.terminations.fall_causes(self.state, self.support_height())
        terminated = self.cfg.terminations.ends(causes) | invalid
        time_outs = self.episode_length_buf >= self.max_episode_length
        dones = terminated | time_outs
        rewards = torch.where(invalid, 0.0, self.rewards.compute(self.state))
        finished_count, finished = self._finished_episode_stats(dones, time_outs, causes)
        self._reset_terrain(dones, time_outs=time_outs)
        log = {
            "Sim/nonfinite_worlds_per_step": nonfinite.sum().float(),
            "Sim/overflow_worlds_per_step": overflow.sum().float(),
            **self.terrain.log(),
            **finished,
        }
        values = torch.stack(list(log.values()))
        return self.state, StepOutputs(rewards, dones, time_outs, tuple(log), values, finished_count, causes)

    def _post_reset(self) -> RobotState:
        """Finish the resets of the envs done (after MuJoCo Warp's), then the next observation."""
        dones = self._step_out.dones
        self._reset_state(dones)
        if self.cfg.delay.max_steps:  # delay randomisation: each episode its own delay
            self.delays.resample(dones, self.cfg.delay.max_steps, self.cfg.delay.undelayed_share)
        self.randomizer.push(self.sim.qvel[:, 0:3], self.episode_length_buf)
        self.state = self._refresh_state()
        self._resample_commands_due()
        self.last_base_pos_w[:] = self.state.base_pos_w
        self._obs.update_(self._compute_observations(dones))
        return self.state

    # ---------------------------------------------------------------------------------- step pieces
    def _apply_actions(self, actions: torch.Tensor) -> None:  # the policy's raw output (N, 8) -> mu, nu
        self._apply_heads({"spinal": actions})

    def _apply_heads(self, raw: dict[str, torch.Tensor]) -> None:
        """Each head's raw output through its action map onto its CPG inputs, its [-1, 1] action into its buffer."""
        for head in self.heads:
            commands, unit = head.action_map(raw[head.name])
            self._head_actions[head.name][:] = unit
            self.cpg.set_inputs(head.action_map.inputs(commands))

    def _refresh_state(self, scan: bool = True) -> RobotState:
        """The RobotState of the simulator now; scan=False leaves the height map empty (N, 0)."""
        sim = self.sim
        # The contact sensor reports the force the foot exerts on the terrain; negate for the force on the foot.
        forces = -sim.sensordata[:, self._foot_sensor_cols].view(self.num_envs, 4, 4)[..., 1:]
        return make_robot_state(
            sim.qpos,
            sim.qvel,
            foot_forces_w=forces,
            trunk_contact=sim.sensordata[:, self._trunk_contact_col] > 0,
            cpg=self.cpg,
            commands=self.commands,
            spinal_action=self.spinal_action,
            descending_action=self.descending_action,
            heading_target=self.heading_target,
            last_base_pos_w=self.last_base_pos_w,
            default_joint_pos=self.default_joint_pos,
            height_map=self._height_map() if scan else self._no_scan,
            contact_threshold=self.cfg.rewards.contact_force_threshold,
            dt=self.dt,
        )

    def _height_map(self) -> torch.Tensor:
        """(N, P) terrain heights at the scan points, yaw-aligned with the trunk; P = 0 without a scanner."""
        if self._scan_points_b is None:
            return self._no_scan
        return self.terrain.scan(self.sim.qpos, self._scan_points_b)

    def poll_overflow(self) -> None:
        """Warn about MJWarp buffer overflows since the last poll (one host sync), naming the sizes to raise."""
        bits = int(self._overflow_seen.item())
        self._overflow_seen.zero_()
        if bits:
            warn(f"{self.sim.describe_overflow(bits)}; the affected worlds were reset")

    def support_height(self) -> torch.Tensor:
        """(N,) mean terrain height under the four feet: what the fall rule measures the trunk against."""
        return self.terrain.heights(self.sim.site_xpos[:, self._foot_sites, :2]).mean(dim=1)

    def _compute_observations(self, just_reset: torch.Tensor) -> TensorDict:
        """Observation groups of self.state; just_reset (N,) restarts those envs' delay histories."""
        clean = self.obs_layout.compute(self.state)
        noisy = clean
        if self.cfg.observations.add_noise:
            noisy = clean + (2.0 * torch.rand_like(clean) - 1.0) * self.obs_layout.noise_vec
        clip = self.cfg.observations.clip
        delayed = self.delays.apply(noisy, just_reset)
        return self._observation_groups(noisy.clamp(-clip, clip), delayed.clamp(-clip, clip), clean.clamp(-clip, clip))

    def _observation_groups(self, noisy: torch.Tensor, delayed: torch.Tensor, clean: torch.Tensor) -> TensorDict:
        """'policy' (the spinal policy's input here; delayed where the delay applies to it), 'critic' (clean)."""
        policy = torch.where(self.delays.spinal.unsqueeze(1), delayed, noisy)
        return TensorDict({"policy": policy, "critic": clean}, batch_size=[self.num_envs], device=self.device)

    def set_delays(
        self, steps: torch.Tensor, columns: torch.Tensor, spinal: torch.Tensor, descending: torch.Tensor
    ) -> None:
        """Per-env delays: steps (N,) policy steps, columns (N, num_obs) which columns, and whose inputs
        (spinal (N,), descending (N,) bools). Histories restart from the next observation."""
        self.delays.set(steps, columns, spinal, descending)
        for graph in (self._pre_physics_graph, self._post_physics_graph, self._post_reset_graph):
            graph.invalidate()  # the captured work read the tensors replaced here

    def set_reward_params(self, params: RewardParams) -> None:
        """Reward parameters from the next step on (a training stage's, hiercpg/rl/stages.py)."""
        self.cfg = dataclasses.replace(self.cfg, rewards=dataclasses.replace(self.cfg.rewards, params=params))
        self.rewards.params = params  # copied in place into the tensors the captured rewards read

    def policy_heads(self) -> tuple[PolicyHead, ...]:
        """The hierarchy's policies in the order they act: here the spinal one alone, reading the whole observation."""
        return (PolicyHead("spinal", self.num_obs, self.spinal_map),)

    def policy_contract(self) -> dict:
        """What this env's learned policy was trained against beyond the sizes (policy_contract())."""
        return policy_contract(self.spinal_map, self.cfg.height_scan)

    def training_state(self) -> dict[str, torch.Tensor]:
        """Env state that training depends on and a resumed run must continue (the terrain levels)."""
        return {f"terrain_{k}": v.clone() for k, v in self.terrain.training_state().items()}

    def load_training_state(self, state: dict[str, torch.Tensor]) -> None:
        """Restore training_state() (any num_envs) and restart every episode on the restored terrain."""
        prefix = "terrain_"
        self.terrain.load_training_state({k[len(prefix) :]: v for k, v in state.items() if k.startswith(prefix)})
        self.restart_all()

    def restart_all(self) -> None:
        """Reset every env (after its terrain changed), without moving the curriculum."""
        everyone = torch.ones(self.num_envs, dtype=torch.bool, device=self.device)
        self._reset_masked(everyone, update_curriculum=False)
        self.state = self._refresh_state()
        self._obs.update_(self._compute_observations(everyone))

    # ---------------------------------------------------------------------------------------- resets
    def reset_idx(self, env_ids: torch.Tensor) -> None:
        """Reset the given envs to a randomised nominal stance with fresh commands."""
        mask = torch.zeros(self.num_envs, dtype=torch.bool, device=self.device)
        mask[env_ids] = True
        self._reset_masked(mask)

    def _reset_masked(self, mask: torch.Tensor, update_curriculum: bool = True) -> None:
        """Reset the envs where mask (N,) is True; fixed-shape ops only (no host sync)."""
        self._reset_terrain(mask, update_curriculum)
        self.sim.reset(mask)
        self._reset_state(mask)

    def _reset_terrain(
        self, mask: torch.Tensor, update_curriculum: bool = True, time_outs: torch.Tensor | None = None
    ) -> None:
        """The curriculum moves the finishing envs by the distance walked vs commanded over the episode, an
        early time-out (runs start at random episode lengths) over the time it ran: a (re)start demotes nobody."""
        walked = torch.linalg.vector_norm(self.sim.qpos[:, 0:2] - self.episode_start_xy, dim=1)
        duration = torch.full_like(walked, self.cfg.episode_length_s)
        if time_outs is not None:
            duration = torch.where(time_outs, (self.steps_run * self.dt).clamp(max=duration), duration)
        commanded = torch.linalg.vector_norm(self.commands[:, :2], dim=1) * duration
        self.terrain.reset(mask, walked, commanded, update_curriculum)

    def _reset_state(self, mask: torch.Tensor) -> None:
        """After MuJoCo Warp's reset: a randomised nominal stance on the env's course, fresh commands."""
        cfg, n = self.cfg.init_state, self.num_envs
        # One draw for all of it, scaled per column: xy, yaw, roll, pitch, 12 joints, linear, angular velocity.
        noise = (2.0 * torch.rand(n, RESET_NOISE_COLUMNS, device=self.device) - 1.0) * self._reset_noise_scale
        xy = self.terrain.env_origins_w[:, :2] + noise[:, 0:2]
        ground_z = self.terrain.heights(xy)
        reset_pose(
            mask, noise, xy, ground_z, self.default_joint_pos, cfg.base_height,
            self.sim.qpos, self.sim.qvel, self.heading_target, self.last_base_pos_w,
        )  # fmt: skip
        column = mask.unsqueeze(1)
        self.cpg.reset_masked(mask)
        if self.randomizer.enabled:
            self.randomizer.randomize(mask)
        self.episode_start_xy[:] = torch.where(column, xy, self.episode_start_xy)
        self.spinal_action.masked_fill_(column, 0.0)
        self.descending_action.masked_fill_(column, 0.0)
        for steps in (self.episode_length_buf, self.steps_run):
            steps.masked_fill_(mask, 0)
        self.commands[:] = torch.where(column, self._sample_commands(), self.commands)

    def _sample_commands(self) -> torch.Tensor:
        """Fresh commands for every env (callers select the envs to update): uniform, or arcsine-distributed."""
        unit = torch.rand(self.num_envs, 3, device=self.device)
        if self.cfg.commands.favour_range_ends:
            unit = 0.5 - 0.5 * torch.cos(torch.pi * unit)
        if self.cfg.commands.vx_draw_exponent != 1.0:  # a config constant: no op in the step when unused
            unit[:, 0] = unit[:, 0].pow(self.cfg.commands.vx_draw_exponent)
        return self._command_low + unit * self._command_span

    def _resample_commands_due(self) -> None:
        """New commands for the envs that crossed a resampling interval."""
        due = (self.episode_length_buf % self._resample_interval == 0) & (self.episode_length_buf > 0)
        self.commands[:] = torch.where(due.unsqueeze(1), self._sample_commands(), self.commands)

    def _finished_episode_stats(
        self, dones: torch.Tensor, time_outs: torch.Tensor, causes: torch.Tensor
    ) -> tuple[torch.Tensor, dict[str, torch.Tensor]]:
        """Count of the episodes ending now and their means (device tensors); zeroes their reward sums."""
        done = dones.float()
        count = done.sum()
        stats = self.rewards.finish_episodes(done, self.cfg.episode_length_s)
        timed_out_count = (time_outs.float() * done).sum()
        self.episode_counts.add_(torch.stack([count, count - timed_out_count]))
        stats.update(termination_shares(done, time_outs, causes, self.commands[:, 0], self._vx_bands))
        return count, stats
