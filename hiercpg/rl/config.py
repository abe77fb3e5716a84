"""PPO and runner settings as frozen dataclasses, converted to rsl_rl 5.x's dict at the last moment."""

from __future__ import annotations

import dataclasses
from dataclasses import asdict, dataclass, field


@dataclass(frozen=True)
class PpoCfg:
    """legged_gym's PPO values (also CPG-RL's)."""

    learning_rate: float = 1e-3
    num_learning_epochs: int = 5
    num_mini_batches: int = 4
    clip_param: float = 0.2
    gamma: float = 0.99
    lam: float = 0.95
    value_loss_coef: float = 1.0
    entropy_coef: float = 0.01
    desired_kl: float = 0.01
    schedule: str = "adaptive"
    max_grad_norm: float = 1.0
    use_clipped_value_loss: bool = True
    class_name: str = "hiercpg.rl.ppo:GraphedPPO"
    """rsl_rl's PPO with an update that reads the GPU once, not ~5 times per minibatch, and replays each
    minibatch's step as one CUDA graph (same arithmetic; hiercpg/rl/ppo.py); "hiercpg.rl.ppo:SyncFreePPO"
    without the graph, "PPO" for rsl_rl's own."""


@dataclass(frozen=True)
class PolicyCfg:
    """Actor and critic MLPs of the paper: hidden layers [512, 256, 128]."""

    hidden_dims: tuple[int, ...] = (512, 256, 128)
    activation: str = "elu"
    init_std: float = 1.0
    max_std: float = 1.0
    """Upper clamp of the action std (network units, x action_scale in the CPG range). Without it the
    entropy bonus drives the std up (to ~6 in our first GPU run, where clipping makes noise cheap) and
    the deterministic policy then walks ~8 % faster than the stochastic one it was trained as."""
    obs_normalization: bool = True
    actor_class: str = "MLPModel"
    """rsl_rl model class of the actor ("module:Class" for one of ours, e.g. phase 3's JointActor)."""
    actor_kwargs: tuple[tuple[str, object], ...] = ()
    """Extra constructor arguments of actor_class, as (name, value) pairs (a frozen config holds no dict)."""


@dataclass(frozen=True)
class TrainStage:
    """From iteration `start` on, a run trains with `overrides` applied on top of its configs, in the command
    line's syntax: `rewards.params.X=V` (the env's reward parameters) and `train.algorithm.entropy_coef=V`,
    the settings a running env and PPO can take without a rebuild (hiercpg/rl/stages.py)."""

    start: int
    overrides: tuple[str, ...]


@dataclass(frozen=True)
class TrainCfg:
    """Runner settings; GPU sizes by default, with the CPU fallbacks that train.py picks without a GPU."""

    experiment_name: str = "a1_spinal"
    seed: int = 1
    num_steps_per_env: int = 24
    max_iterations: int = 1500
    save_interval: int = 50
    algorithm: PpoCfg = field(default_factory=PpoCfg)
    policy: PolicyCfg = field(default_factory=PolicyCfg)
    stages: tuple[TrainStage, ...] = ()
    """Later stages of one run's recipe, each from its start iteration on (a resumed run enters the stage its
    iteration is in), applied over the command line's overrides; `train.stages=[]` trains without them."""
    logger: str = "tensorboard"
    cpu_num_envs: int = 64
    """num_envs used on a machine without a GPU unless --num_envs is given."""
    cpu_max_iterations: int = 30
    """max_iterations used on a machine without a GPU unless --max_iterations is given."""
    check_for_nan: bool = False
    """rsl_rl's NaN check of every step's outputs (a host sync per step); off because the env already resets
    worlds whose physics went non-finite and zeroes their reward (tests/test_env.py)."""
    tf32: bool = True
    """TensorFloat-32 matmuls for the MLPs on CUDA (rsl_rl leaves PyTorch's full-precision default)."""

    def with_plain_actor(self) -> TrainCfg:
        """The same networks as plain MLPModels: what each head of a phase-3 joint actor exports as."""
        plain = dataclasses.replace(self.policy, actor_class="MLPModel", actor_kwargs=())
        return dataclasses.replace(self, policy=plain)

    def to_rsl_rl(self) -> dict:
        """The train_cfg dict that rsl_rl's OnPolicyRunner expects (a fresh dict each call)."""
        actor = {
            "class_name": self.policy.actor_class,
            **dict(self.policy.actor_kwargs),
            "hidden_dims": list(self.policy.hidden_dims),
            "activation": self.policy.activation,
            "obs_normalization": self.policy.obs_normalization,
            "distribution_cfg": {
                "class_name": "hiercpg.rl.distribution:SyncFreeGaussian",
                "init_std": self.policy.init_std,
                "std_range": (1e-3, self.policy.max_std),
                "std_type": "scalar",
            },
        }
        critic = {
            "class_name": "MLPModel",
            **{key: actor[key] for key in ("hidden_dims", "activation", "obs_normalization")},
        }
        return {
            "seed": self.seed,
            "num_steps_per_env": self.num_steps_per_env,
            "save_interval": self.save_interval,
            "run_name": self.experiment_name,
            "logger": self.logger,
            "check_for_nan": self.check_for_nan,
            "tf32": self.tf32,
            "obs_groups": {"actor": ["policy"], "critic": ["critic"]},
            "algorithm": asdict(self.algorithm),
            "actor": actor,
            "critic": critic,
        }
