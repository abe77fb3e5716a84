"""The A1 tasks of the paper, registered by name."""

from hiercpg.registry import Task, register
from hiercpg.tasks import a1_spinal

register(
    Task(
        "a1_spinal",
        a1_spinal.ENV_CLASS,
        a1_spinal.env_cfg,
        a1_spinal.train_cfg,
        "Phase 1: spinal CPG policy (mu, nu of 4 legs) on flat ground",
    )
)
