"""The A1 tasks of the paper, registered by name (get_task, task_names)."""

from hiercpg.tasks import a1_descending, a1_descending_climb, a1_joint, a1_spinal, a1_spinal_robust
from hiercpg.tasks.hierarchy import env_factory, frozen_spinal_heads, joint_heads
from hiercpg.tasks.registry import Task, get_task, register, task_names

__all__ = ["Task", "get_task", "register", "task_names"]

register(
    Task(
        "a1_spinal",
        a1_spinal.ENV_CLASS,
        a1_spinal.env_cfg,
        a1_spinal.train_cfg,
        "Phase 1: spinal CPG policy (mu, nu of 4 legs) on flat ground",
    )
)
register(
    Task(
        "a1_spinal_robust",
        a1_spinal_robust.ENV_CLASS,
        a1_spinal_robust.env_cfg,
        a1_spinal_robust.train_cfg,
        "Phase 1 on randomised robots (masses, friction, motors, PD gains, joints, pushes) for transfer",
    )
)
register(
    Task(
        "a1_descending",
        a1_descending.ENV_CLASS,
        a1_descending.env_cfg,
        a1_descending.train_cfg,
        "Phase 2: descending policy (x_off, z_off of 4 legs) over the frozen spinal policy, curriculum terrain",
        env_factory(a1_descending.ENV_CLASS),
        frozen_spinal_heads,
    )
)
register(
    Task(
        "a1_descending_climb",
        a1_descending_climb.ENV_CLASS,
        a1_descending_climb.env_cfg,
        a1_descending_climb.train_cfg,
        "Phase 2's previous recipe (no heading, the scan to 0.5 m ahead, linear levels)",
        env_factory(a1_descending_climb.ENV_CLASS),
        frozen_spinal_heads,
    )
)
register(
    Task(
        "a1_joint",
        a1_joint.ENV_CLASS,
        a1_joint.env_cfg,
        a1_joint.train_cfg,
        "Phase 3: both policies fine-tuned together from the committed spinal and climbing policies",
        env_factory(a1_joint.ENV_CLASS),
        joint_heads,
    )
)
