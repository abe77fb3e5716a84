"""hiercpg.sim: zero-copy views, subset resets through the captured reset graph, overflow reporting."""

from __future__ import annotations

from unittest import mock

import mujoco
import numpy as np
import pytest
import torch
import warp as wp

from hiercpg import A1_XML
from hiercpg.envs.robot import foot_sensor_columns
from hiercpg.sim import Simulation, SimulationCfg
from hiercpg.terrain import FlatTerrain, FlatTerrainCfg


def a1_on_flat(num_envs: int) -> mujoco.MjModel:
    spec = mujoco.MjSpec.from_file(str(A1_XML))
    FlatTerrain(FlatTerrainCfg(), num_envs, "cpu").add_to_spec(spec)
    return spec.compile()


def make_sim(num_envs: int = 3, cfg: SimulationCfg | None = None, decimation: int = 2) -> Simulation:
    sim = Simulation(a1_on_flat(num_envs), num_envs, "cpu", cfg or SimulationCfg())
    sim.set_substeps(lambda: None, decimation)
    return sim


def test_views_share_memory_with_warp() -> None:
    sim = make_sim()
    sim.qpos[1, 0] = 3.5
    assert sim.data.qpos.numpy()[1, 0] == 3.5
    assert sim.qpos.data_ptr() == wp.to_torch(sim.data.qpos).data_ptr()


def test_reset_touches_only_masked_worlds() -> None:
    sim = make_sim()
    sim.qvel[:, 6:] = 1.0
    for _ in range(3):
        sim.step()
    before_qpos, before_time = sim.qpos.clone(), sim.time.clone()
    assert (before_time > 0).all()
    sim.reset(torch.tensor([False, True, False]))
    assert torch.equal(sim.qpos[[0, 2]], before_qpos[[0, 2]])
    assert torch.equal(sim.time[[0, 2]], before_time[[0, 2]])
    assert sim.time[1] == 0 and (sim.qvel[1] == 0).all()
    assert torch.allclose(sim.qpos[1], torch.tensor(sim.mj_model.qpos0, dtype=torch.float32))
    # An all-False mask (what the env replays every step) changes nothing.
    snapshot = sim.qpos.clone()
    sim.reset(torch.zeros(3, dtype=torch.bool))
    assert torch.equal(sim.qpos, snapshot)


def test_overflow_description_names_the_buffer_to_raise() -> None:
    sim = make_sim(1)
    text = sim.describe_overflow(1 | 8)
    assert "njmax" in text and "nconmax" in text and f"njmax={sim.cfg.njmax}" in text
    assert sim.overflow_worlds().shape == (1,)


def test_preload_loads_the_named_warp_modules_and_skips_unknown_names() -> None:
    import warp as wp

    import hiercpg.cpg  # noqa: F401 (the module must be imported to be preloaded)
    from hiercpg.sim.precompile import preload_kernels

    assert preload_kernels("cpu", ("hiercpg.cpg", "no.such.module"), max_workers=2) == 1
    assert wp.get_module("hiercpg.cpg").execs  # loaded (compiled or read from warp's cache) on the CPU


BALL_ON_A_SEAM = """
<mujoco>
  <worldbody>
    <geom name="left" type="box" size="0.1 0.1 0.1" pos="-0.1 0 -0.1"/>
    <geom name="right" type="box" size="0.1 0.1 0.1" pos="0.1 0 -0.1"/>
    <body name="ball" pos="0 0 0.0195">
      <freejoint/>
      <geom name="ball" type="sphere" size="0.02" mass="0.1"/>
    </body>
  </worldbody>
  <sensor>
    <contact name="ball_force" geom1="ball" data="found force" reduce="netforce"/>
  </sensor>
</mujoco>
"""


def test_compile_ahead_names_every_module_a_step_launches_and_runs_no_kernel() -> None:
    from hiercpg.sim.precompile import compile_ahead

    sim = make_sim(2)
    sim.qvel[:, 6:] = 1.0
    before = sim.qpos.clone(), sim.qvel.clone(), sim.time.clone()
    named = compile_ahead(sim._substeps, "cpu", max_workers=2)
    assert all(torch.equal(a, b) for a, b in zip(before, (sim.qpos, sim.qvel, sim.time), strict=True))
    launched: set[str] = set()
    launch, launch_tiled = wp.launch, wp.launch_tiled

    def spy(kernel: wp.Kernel, dim: object, *args: object, **kwargs: object) -> None:
        if 0 not in np.atleast_1d(dim):  # an empty launch loads nothing
            launched.add(kernel.module.name)
        return launch(kernel, dim, *args, **kwargs)

    def spy_tiled(kernel: wp.Kernel, **kwargs: object) -> None:
        launched.add(kernel.module.name)
        return launch_tiled(kernel, **kwargs)

    spies = mock.patch.object(wp, "launch", spy), mock.patch.object(wp, "launch_tiled", spy_tiled)
    with spies[0], spies[1], wp.ScopedDevice("cpu"):
        sim._substeps()  # the real, eager step
    assert (sim.time > before[2]).all()
    assert "mujoco_warp._src.smooth" in named and any("narrowphase" in name for name in named)
    assert set(named) == launched


def test_a_failed_compile_ahead_warns_and_the_step_compiles_lazily(capsys, monkeypatch) -> None:
    from hiercpg.sim import simulation

    def broken(launches, device, max_workers=None):
        raise RuntimeError("an unknown launch")

    monkeypatch.setattr(simulation, "compile_ahead", broken)
    sim = make_sim(1)
    sim.step()
    assert (sim.time > 0).all()
    assert "compiling the step's kernels ahead failed; they compile at first launch (an unknown launch)" in (
        capsys.readouterr().err
    )


@pytest.mark.parametrize("failures", [1, 2])
def test_a_failed_capture_is_tried_once_more(capsys, monkeypatch, failures: int) -> None:
    from hiercpg.sim import simulation

    real, attempts = wp.ScopedCapture, []

    class FailingCapture(real):  # the capture runs, then ends as a failed CUDA capture would
        def __exit__(self, *exc: object) -> None:
            super().__exit__(*exc)
            attempts.append(1)
            if len(attempts) <= failures:
                raise RuntimeError("CUDA graph capture failed. Warp CUDA error 906\nmore")

    monkeypatch.setattr(simulation.wp, "ScopedCapture", FailingCapture)
    if failures == 2:  # a second failure is the error it was
        with pytest.raises(RuntimeError, match="capture failed"):
            make_sim(1)
        return
    sim = make_sim(1)
    sim.step()
    assert sim.uses_graph and (sim.time > 0).all()
    assert "capturing the step failed, trying once more (CUDA graph capture failed. Warp CUDA error 906)" in (
        capsys.readouterr().err
    )


def test_contact_sensor_maxmatch_caps_the_matches_and_flags_an_overflow() -> None:
    """A ball resting on the seam of two boxes touches both: one match too few sets MuJoCo Warp's
    CONTACT_MATCH bit (64, so the env resets the world); two give the model default's force."""
    model = mujoco.MjModel.from_xml_string(BALL_ON_A_SEAM)

    def settle(maxmatch: int | None) -> Simulation:
        sim = Simulation(model, 2, "cpu", SimulationCfg(contact_sensor_maxmatch=maxmatch, use_graph=False))
        sim.set_substeps(lambda: None, 5)
        sim.step()
        return sim

    default, one, two = settle(None), settle(1), settle(2)
    assert default.model.opt.contact_sensor_maxmatch == 64 and one.model.opt.contact_sensor_maxmatch == 1
    assert (one.overflow_worlds() & 64).all() and "contact_sensor_maxmatch" in one.describe_overflow(64)
    assert not (two.overflow_worlds() & 64).any() and not (default.overflow_worlds() & 64).any()
    assert (default.sensordata[:, 0] == 2).all()  # "found": the sensor matched both contacts
    assert torch.allclose(two.sensordata, default.sensordata)
    assert not torch.allclose(one.sensordata, default.sensordata)  # one of the two boxes' forces is lost


def test_sensors_on_the_last_substep_only_give_the_same_state_and_sensordata() -> None:
    """Skipping the sensors on all but the last substep changes no physics and no value step() leaves,
    and launches the contact sensors' sort once per step instead of once per substep."""
    sims = [make_sim(2, SimulationCfg(sensors_every_substep=every), decimation=4) for every in (True, False)]
    for sim in sims:
        sim.qvel[:, 6:] = torch.tensor([[0.5], [-0.5]])
    for _ in range(3):  # the default pose presses the feet into the ground: contact forces
        for sim in sims:
            sim.step()
    every, last = sims
    feet = every.sensordata[:, foot_sensor_columns(every.sensor_slice)].view(2, 4, 4)
    assert (feet[..., 0] > 0).any() and feet[..., 1:].abs().sum() > 0
    for name in ("qpos", "qvel", "sensordata"):
        assert torch.equal(getattr(every, name), getattr(last, name)), name
    sorts: list[str] = []
    launch_tiled = wp.launch_tiled  # MuJoCo Warp launches the contact sort as a tiled kernel

    def spy(kernel: wp.Kernel, *args: object, **kwargs: object) -> None:
        if "contact_sort" in kernel.key:
            sorts.append(kernel.key)
        return launch_tiled(kernel, *args, **kwargs)

    counts = {}
    for sim in sims:
        sorts.clear()
        with mock.patch.object(wp, "launch_tiled", spy), wp.ScopedDevice("cpu"):
            sim._substeps()
        counts[sim.cfg.sensors_every_substep] = len(sorts)
        assert sim.model.opt.disableflags == sim.mj_model.opt.disableflags  # restored after the step
    assert counts == {True: 4, False: 1}


DELAYED_SENSOR = """
<mujoco>
  <worldbody><body><joint name="hinge"/><geom size="0.1"/></body></worldbody>
  <sensor><jointpos joint="hinge" nsample="3" delay="0.002"/></sensor>
</mujoco>
"""


def test_sensors_are_skipped_on_early_substeps_unless_a_sensor_keeps_a_history() -> None:
    from hiercpg.sim import simulation

    flags_seen: list[bool] = []
    step = simulation.mjw.step

    def spy(model, data) -> None:
        flags_seen.append(bool(model.opt.disableflags & simulation.mjw.DisableBit.SENSOR))
        return step(model, data)

    delayed = mujoco.MjModel.from_xml_string(DELAYED_SENSOR)
    for mj_model, expected in ((a1_on_flat(1), [True, True, False]), (delayed, [False, False, False])):
        sim = Simulation(mj_model, 1, "cpu", SimulationCfg(use_graph=False, preload_kernels=False))
        sim.set_substeps(lambda: None, 3)
        flags_seen.clear()
        with mock.patch.object(simulation.mjw, "step", spy):
            sim.step()
        assert flags_seen == expected


def test_solver_iterations_most_is_what_the_slowest_world_took() -> None:
    """Robots dropped onto the ground with flailing joints: the solver needs several iterations, and the
    batch's count (what a GPU's solver loop runs for all worlds) is the largest world's, not the mean."""
    sim = make_sim(4, SimulationCfg(use_graph=False), decimation=1)
    sim.qpos[:, 2] = 0.3
    sim.qvel[:, 6:] = torch.linspace(-20.0, 20.0, 4 * 12).reshape(4, 12)
    for _ in range(10):
        sim.step()
    niter = sim.data.solver_niter.numpy()
    assert sim.solver_iterations_most() == niter.max() >= 2
    assert sim.solver_iterations_most() >= sim.solver_iterations_per_world() == pytest.approx(niter.mean())


def test_solver_iterations_caps_the_solver_loop_of_every_world() -> None:
    """The A1 dropped on flat ground under random motor commands: the MJCF's cap of 10 lets the first steps
    iterate 4-6 times; a cap of 2 stops every world at 2. Bad caps are refused."""

    def most_iterations(cap: int | None) -> list[int]:
        torch.manual_seed(0)
        sim = make_sim(4, SimulationCfg(solver_iterations=cap, use_graph=False))
        counts = []
        for _ in range(5):
            sim.ctrl[:] = torch.randn_like(sim.ctrl) * 30.0
            sim.step()
            counts.append(sim.solver_iterations_most())
        return counts

    assert max(most_iterations(None)) > 2
    assert max(most_iterations(2)) == 2
    with pytest.raises(ValueError, match="solver_iterations must be at least 1"):
        SimulationCfg(solver_iterations=0)


BOX_ON_A_BOX = """
<mujoco>
  <worldbody>
    <geom name="ground" type="box" size="0.5 0.5 0.1" pos="0 0 -0.1"/>
    <body name="crate" pos="0.05 0 0.06">
      <freejoint/>
      <geom name="crate" type="box" size="0.1 0.08 0.05" mass="1"/>
    </body>
  </worldbody>
</mujoco>
"""


@pytest.mark.parametrize("native_ccd", [True, False])
def test_a_box_rests_on_a_box_with_either_box_box_collider(native_ccd: bool) -> None:
    """native_ccd=False sets mjDSBL_NATIVECCD (MuJoCo Warp's primitive box-box test); the crate then settles
    on the ground box as it does under GJK/EPA: resting on its face, 0.05 m up, with contacts."""
    model = mujoco.MjModel.from_xml_string(BOX_ON_A_BOX)
    sim = Simulation(model, 2, "cpu", SimulationCfg(native_ccd=native_ccd, use_graph=False))
    flag = int(mujoco.mjtDisableBit.mjDSBL_NATIVECCD)
    assert bool(sim.model.opt.disableflags & flag) is not native_ccd
    assert model.opt.disableflags & flag == 0  # the caller's MjModel is left as it was
    sim.set_substeps(lambda: None, 50)
    for _ in range(4):
        sim.step()
    assert int(sim.data.nacon.numpy()[0]) >= 2 * 4  # each world's crate on the ground on its four corners
    assert torch.allclose(sim.qpos[:, 2], torch.tensor(0.05), atol=2e-3)
    assert sim.qvel.abs().max() < 1e-2
