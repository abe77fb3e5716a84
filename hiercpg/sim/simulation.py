"""Batched MuJoCo Warp simulation behind zero-copy torch views.

`Simulation` compiles nothing itself: it takes a compiled `mujoco.MjModel`, puts it on the device for
`num_envs` worlds, exposes the state as torch tensors that share memory with the warp arrays, and
captures the whole decimation loop (a caller-supplied pre-substep launch + `mujoco_warp.step`, N
times) into one graph on CUDA and on warp's CPU device. Write into the views in place only: the
captured graph keeps the addresses it saw at capture time.
"""

from __future__ import annotations

import gc
import time
from collections.abc import Callable
from dataclasses import dataclass

import mujoco
import mujoco_warp as mjw
import numpy as np
import torch
import warp as wp

from hiercpg.log import warn
from hiercpg.sim.precompile import STEP_MODULES, compile_ahead, preload_kernels

OVERFLOW_HINTS = {
    1: "constraint rows (raise njmax)",
    4: "broadphase pairs (raise nconmax)",
    8: "contacts (raise nconmax)",
    16: "CCD buffers (raise nccdmax)",
    32: "height-field prisms",
    64: "contact sensor matches (raise SimulationCfg.contact_sensor_maxmatch)",
}


BUFFER_OVERFLOW_BITS = 511
"""MJWarp overflow bits that mean dropped contacts or constraints (NEFC .. EPA_HORIZON); the ITERATIONS
and LS_ITERATIONS bits only say that the solver used its whole iteration budget."""


COMPILE_CHOICES = ("off", "cuda", "always")


def sensors_keep_history(mj_model: mujoco.MjModel) -> bool:
    """Whether any sensor samples into a history buffer (MuJoCo's sensor nsample, delay or interval): those
    need every substep, so Simulation then evaluates the sensors at every substep."""
    return bool(mj_model.sensor_history[:, 0].any() or mj_model.sensor_delay.any() or mj_model.sensor_interval.any())


@dataclass(frozen=True)
class SimulationCfg:
    """MuJoCo Warp buffer sizes and graph use."""

    nconmax: int = 24
    """Contacts per world on average (the pool holds nconmax * num_envs)."""
    njmax: int = 128
    """Constraint rows per world (hard cap)."""
    contact_sensor_maxmatch: int | None = None
    """Contacts one contact sensor may match per world (MuJoCo Warp sorts that many every substep for each
    sensor); None keeps the model's (64 unless the MJCF sets it). A match past it sets an overflow bit and
    the world is reset, as for the other buffers."""
    solver_iterations: int | None = None
    """Cap on the constraint solver's iterations per substep; None keeps the MJCF's (10). On a GPU the solver
    loop runs until the batch's slowest world converges (5 iterations at 4096 walking robots, 1 standing),
    so a lower cap bounds that loop for every world, at the cost of unconverged contacts in the slowest."""
    sensors_every_substep: bool = False
    """Evaluate MuJoCo's sensors at every substep. Off: only at the last substep of a step(), the one whose
    sensordata callers read (the same values: a sensor without a history buffer reads the current state;
    models with delayed or sampled sensors keep every substep); the contact sensors' match and sort kernels
    are the largest of the physics after the solver."""
    use_graph: bool = True
    """Capture the decimation loop into one graph (CUDA with a mempool, or warp's CPU device)."""
    capture_env_step: bool = True
    """Also replay the env's torch work around the physics as CUDA graphs (hiercpg.sim.TorchGraph; CUDA only;
    tests/test_torch_graph.py compares it with the eager step on the GPU)."""
    preload_kernels: bool = True
    """Compile the warp modules the step uses in parallel before the first step: the import-time ones
    (preload_kernels()) and MuJoCo Warp's per-model ones (compile_ahead(), before each capture)."""
    native_ccd: bool = True
    """Collide box pairs (here the trunk with the terrain's boxes) by GJK/EPA, MuJoCo Warp's default. False sets
    mjDSBL_NATIVECCD: its primitive box-box test instead, and, where box-box is the model's only convex pair
    (the A1 on boxes), no GJK/EPA kernel is launched at all."""
    compile_env_step: str = "off"
    """torch.compile (inductor) the env's torch blocks, fusing their hundreds of small ops: "off", "cuda" (on
    CUDA devices only) or "always" (warp's CPU device too; tests/test_compiled_step.py checks it there)."""

    def __post_init__(self) -> None:
        if self.solver_iterations is not None and self.solver_iterations < 1:
            raise ValueError(f"solver_iterations must be at least 1 (got {self.solver_iterations})")
        if self.contact_sensor_maxmatch is not None and self.contact_sensor_maxmatch < 1:
            raise ValueError(f"contact_sensor_maxmatch must be at least 1 (got {self.contact_sensor_maxmatch})")
        if self.compile_env_step not in COMPILE_CHOICES:
            raise ValueError(f"compile_env_step must be one of {COMPILE_CHOICES} (got '{self.compile_env_step}')")

    def compiles_on(self, device: str) -> bool:
        """Whether the env's torch blocks are compiled on this torch device."""
        return self.compile_env_step == "always" or (self.compile_env_step == "cuda" and device.startswith("cuda"))


class Simulation:
    """N worlds of one MjModel on a torch/warp device, stepped `decimation` substeps per `step()`."""

    def __init__(
        self,
        mj_model: mujoco.MjModel,
        num_envs: int,
        device: str,
        cfg: SimulationCfg,
        kernel_modules: tuple[str, ...] = (),
    ) -> None:
        """kernel_modules: the caller's warp modules that its substeps launch, compiled ahead with MuJoCo Warp's."""
        self.mj_model = mj_model
        self.num_envs = num_envs
        self.device = device
        self.cfg = cfg
        self.wp_device = wp.get_device(device)
        self._step_spans: list | None = None
        if cfg.preload_kernels:
            preload_kernels(device, STEP_MODULES + kernel_modules)
        with wp.ScopedDevice(self.wp_device):
            self.model = mjw.put_model(mj_model)
            self.model.opt.warn_overflow = 0  # we poll data.overflow instead of printing from the device
            if cfg.contact_sensor_maxmatch is not None:
                self.model.opt.contact_sensor_maxmatch = cfg.contact_sensor_maxmatch
            if not cfg.native_ccd:  # read while launching, like the other option flags
                self.model.opt.disableflags |= int(mjw.DisableBit.NATIVECCD)
            if cfg.solver_iterations is not None:  # a launch argument of the solver's kernels: no recompile
                self.model.opt.iterations = cfg.solver_iterations
            # make_data (not put_data): the default pose may overlap the terrain; callers set the state.
            self.data = mjw.make_data(mj_model, nworld=num_envs, nconmax=cfg.nconmax, njmax=cfg.njmax)
            self._reset_mask = wp.zeros(num_envs, dtype=bool)
        if self.wp_device.is_cuda:
            # Run torch on warp's stream so that torch ops and captured graphs stay ordered.
            stream = torch.cuda.ExternalStream(wp.get_stream(self.wp_device).cuda_stream, device=device)
            torch.cuda.set_stream(stream)
        view = wp.to_torch
        self.qpos = view(self.data.qpos)
        """(N, nq) generalized positions: base pos (world), base quat (wxyz), joint angles."""
        self.qvel = view(self.data.qvel)
        """(N, nv): base linear velocity (world frame), base angular velocity (body frame), joints."""
        self.ctrl = view(self.data.ctrl)
        self.sensordata = view(self.data.sensordata)
        self.geom_xpos = view(self.data.geom_xpos)
        self.xpos = view(self.data.xpos)
        """(N, nbody, 3) body positions (world), one substep behind qpos after step()."""
        self.xmat = view(self.data.xmat)
        self.site_xpos = view(self.data.site_xpos)
        self.time = view(self.data.time)
        self._reset_mask_t = view(self._reset_mask)
        self._overflow = view(self.data.overflow)
        self._overflow_masks = 1 << torch.arange(12, device=device, dtype=torch.int32)
        self._graph: wp.Graph | None = None
        self._reset_graph: wp.Graph | Callable[[], None] | None = None
        self._substeps: Callable[[], None] | None = None

    def per_world_model_fields(self, names: tuple[str, ...]) -> dict[str, torch.Tensor]:
        """Give each world its own copy of these model fields (domain randomisation); (N, ...) torch views.

        MuJoCo Warp indexes a model field by world modulo its leading size, so a field widened to num_envs
        rows is read per world. Widen before set_substeps(): the captured graphs keep the arrays they saw (a
        field already widened can be asked for at any time).
        """
        views = {}
        for name in names:
            array = getattr(self.model, name)
            shared = wp.to_torch(array)
            if shared.shape[0] != self.num_envs:
                if self._graph is not None:
                    raise RuntimeError("per_world_model_fields() must widen a field before set_substeps() captures")
                widened = shared[:1].expand(self.num_envs, *shared.shape[1:]).clone()
                array = wp.from_torch(widened, dtype=array.dtype)
                setattr(self.model, name, array)
            views[name] = wp.to_torch(array)
        return views

    def set_substeps(self, pre_substep: Callable[[], None], decimation: int) -> None:
        """Define one `step()` as `decimation` x (pre_substep(); mujoco_warp.step) and capture it.

        pre_substep must only launch warp work (it runs once, at capture time, when a graph is used).
        """

        opt = self.model.opt
        sensors_on = opt.disableflags
        skip_sensors = not (self.cfg.sensors_every_substep or sensors_keep_history(self.mj_model))
        sensors_off = sensors_on | int(mjw.DisableBit.SENSOR) if skip_sensors else sensors_on

        def substeps() -> None:
            # disableflags is read while launching (at capture time, with a graph), not on the device
            try:
                for substep in range(decimation):
                    pre_substep()
                    opt.disableflags = sensors_on if substep == decimation - 1 else sensors_off
                    mjw.step(self.model, self.data)
            finally:
                opt.disableflags = sensors_on

        self._substeps = substeps
        self._graph = self._capture(substeps)

    def _capture(self, launches: Callable[[], None]) -> wp.Graph | None:
        """Compile `launches`' kernels ahead, run it once eagerly (compiling the rest), then capture it if possible."""
        with wp.ScopedDevice(self.wp_device):
            if self.cfg.preload_kernels:
                try:
                    compile_ahead(launches, self.device)
                except Exception as error:  # an engine path the dry run does not know: warp's lazy compile
                    warn(f"compiling the step's kernels ahead failed; they compile at first launch ({error})")
            launches()
            if not self._can_capture():
                return None
            gc.disable()  # a finalizer running during capture would be recorded
            try:
                return self._capture_once_more_on_failure(launches)
            finally:
                gc.enable()

    def _capture_once_more_on_failure(self, launches: Callable[[], None]) -> wp.Graph:
        """Capture `launches`, and once more if that fails: a capture can fail once and then succeed (warp CUDA
        error 906, a memset on the legacy stream during the capture, with other processes on the GPU)."""
        try:
            return self._capture_now(launches)
        except RuntimeError as error:
            warn(f"capturing the step failed, trying once more ({str(error).splitlines()[0][:200]})")
            wp.synchronize_device(self.wp_device)
            return self._capture_now(launches)

    def _capture_now(self, launches: Callable[[], None]) -> wp.Graph:
        with wp.ScopedCapture(device=self.wp_device) as capture:
            launches()
        return capture.graph

    def _can_capture(self) -> bool:
        if not self.cfg.use_graph:
            return False
        if self.wp_device.is_cpu:
            return True
        if not wp.is_conditional_graph_supported():
            self.model.opt.graph_conditional = False  # solver then runs a fixed iteration count
        return wp.is_mempool_enabled(self.wp_device)

    @property
    def uses_graph(self) -> bool:
        """Whether step() replays a captured graph."""
        return self._graph is not None

    def time_steps(self, spans: list | None) -> None:
        """Record each step() from now on into spans (None: stop): a (start, end) pair of CUDA events on a GPU,
        which time the work without waiting for it, or the seconds it took on the CPU (the bench's hook)."""
        self._step_spans = spans

    def step(self) -> None:
        """Advance all worlds by one policy step (the substeps given to set_substeps)."""
        if self._step_spans is None:
            self._step()
        elif self.wp_device.is_cuda:
            begin, end = torch.cuda.Event(enable_timing=True), torch.cuda.Event(enable_timing=True)
            begin.record()
            self._step()
            end.record()
            self._step_spans.append((begin, end))
        else:
            start = time.perf_counter()
            self._step()
            self._step_spans.append(time.perf_counter() - start)

    def _step(self) -> None:
        if self._substeps is None:
            raise RuntimeError("Simulation.set_substeps() must be called before step()")
        if self._graph is not None:
            wp.capture_launch(self._graph)
        else:
            with wp.ScopedDevice(self.wp_device):
                self._substeps()

    def reset(self, mask: torch.Tensor) -> None:
        """Reset the worlds where mask (N,) is True to the model defaults (qpos0, zero velocity, no warm start).

        One captured graph over all worlds (mujoco_warp.reset_data with a mask): no host sync, so it can
        run every step with an all-False mask.
        """
        self._reset_mask_t[:] = mask
        if self._reset_graph is None:
            self._reset_graph = self._capture(self._reset_launches) or self._reset_launches
        if callable(self._reset_graph):
            with wp.ScopedDevice(self.wp_device):
                self._reset_graph()
        else:
            wp.capture_launch(self._reset_graph)

    def _reset_launches(self) -> None:
        mjw.reset_data(self.model, self.data, reset=self._reset_mask)

    def overflow_worlds(self) -> torch.Tensor:
        """(N,) int bitmask of MJWarp overflow bits per world (cleared by reset)."""
        return self._overflow

    def invalid_worlds(self) -> tuple[torch.Tensor, torch.Tensor]:
        """(non-finite, overflowed) (N,) bools: worlds whose physics cannot be trusted (callers reset them)."""
        finite = torch.isfinite(self.qpos).all(dim=1) & torch.isfinite(self.qvel).all(dim=1)
        return ~finite, (self._overflow & BUFFER_OVERFLOW_BITS) != 0

    def overflow_bits(self) -> torch.Tensor:
        """OR of the buffer-overflow bits over all worlds, as an int32 scalar tensor (no host sync)."""
        bits = (self._overflow.unsqueeze(1) & self._overflow_masks & BUFFER_OVERFLOW_BITS).ne(0).any(dim=0)
        return (bits.to(torch.int32) * self._overflow_masks).sum().to(torch.int32)

    def describe_overflow(self, bits: int) -> str:
        """Human-readable overflow bits with the buffer sizes to raise."""
        names = [hint for bit, hint in OVERFLOW_HINTS.items() if bits & bit]
        other = bits & ~sum(OVERFLOW_HINTS)
        if other:
            names.append(f"other bits {other}")
        return f"{', '.join(names)} overflowed (nconmax={self.cfg.nconmax}, njmax={self.cfg.njmax})"

    def name_to_id(self, kind: mujoco.mjtObj, name: str) -> int:
        """MuJoCo id of a named object, with a clear error for a missing name."""
        index = mujoco.mj_name2id(self.mj_model, kind, name)
        if index < 0:
            raise ValueError(f"the model has no {kind.name.removeprefix('mjOBJ_').lower()} named '{name}'")
        return index

    def sensor_slice(self, name: str) -> slice:
        """Columns of `sensordata` that hold the named sensor."""
        sid = self.name_to_id(mujoco.mjtObj.mjOBJ_SENSOR, name)
        adr = int(self.mj_model.sensor_adr[sid])
        return slice(adr, adr + int(self.mj_model.sensor_dim[sid]))

    def solver_iterations_per_world(self) -> float:
        """Mean constraint-solver iterations of the last substep per world (synchronizes the device)."""
        return float(np.asarray(self.data.solver_niter.numpy()).mean())

    def solver_iterations_most(self) -> int:
        """The most solver iterations any world took in the last substep: on a GPU the whole batch's (syncs)."""
        return int(np.asarray(self.data.solver_niter.numpy()).max())

    def contacts_per_world(self) -> float:
        """Mean number of active contacts per world (synchronizes the device)."""
        return float(np.asarray(self.data.nacon.numpy()).sum()) / self.num_envs

    def broadphase_pairs_per_world(self) -> float:
        """Mean number of geom pairs the broadphase passed to the narrowphase per world (synchronizes the
        device): with the contacts, what the shared pool of nconmax * num_envs must hold."""
        return float(np.asarray(self.data.ncollision.numpy()).sum()) / self.num_envs
