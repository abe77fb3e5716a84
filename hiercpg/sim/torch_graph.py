"""Replay a block of torch work as one CUDA graph instead of hundreds of small kernel launches.

The env's work around the physics graph is a few hundred tiny torch ops per policy step; issuing them
one by one costs more CPU time than the GPU needs to run them. A `TorchGraph` runs its function eagerly
on the first call (that call is the warm-up and does the real work), captures it on the second and
replays it from then on. With `compile=True` the function is first handed to torch.compile (inductor),
which fuses the small ops into a few generated kernels; the graph then replays those.

What the function may do: torch ops (and plain warp launches) on the current stream, no host sync, no
warp graph launch. What it reads must live in tensors that are updated in place; the tensors it returns
are the graph's static outputs, rewritten by every replay, so callers copy what they keep across calls.
"""

from __future__ import annotations

import gc
from collections.abc import Callable
from typing import Any

import torch

from hiercpg.log import warn


class TorchGraph:
    """`fn()` run eagerly once, then captured into a CUDA graph and replayed (eager throughout on a CPU)."""

    def __init__(self, fn: Callable[[], Any], enabled: bool, compile: bool = False, backend: Any = "inductor") -> None:
        self.name = getattr(fn, "__name__", "a step block")
        self._eager = fn
        self.fn = torch.compile(fn, dynamic=False, backend=backend) if compile else fn
        self.enabled = enabled
        self._warm = False
        self._graph: torch.cuda.CUDAGraph | None = None
        self._outputs: Any = None

    @property
    def captured(self) -> bool:
        return self._graph is not None

    @property
    def compiled(self) -> bool:
        """Whether fn runs torch.compile'd code (False with compile off, or after a failed compile)."""
        return self.fn is not self._eager

    def invalidate(self) -> None:
        """Capture again (after the tensors or values the function reads were replaced): the next call runs fn
        outside a capture, where torch.compile may recompile for the new values, and the call after it captures."""
        self._graph, self._outputs, self._warm = None, None, False

    def __call__(self) -> Any:
        if self._graph is not None:
            self._graph.replay()
            return self._outputs
        if not self._warm:
            self._warm = True
            return self._first_call()
        if not self.enabled:
            return self.fn()
        graph = torch.cuda.CUDAGraph()
        gc.disable()  # a finalizer freeing tensors during capture would corrupt the graph's pool
        try:
            with torch.cuda.graph(graph, stream=torch.cuda.current_stream()):
                outputs = self.fn()
        except RuntimeError as error:  # e.g. an op that syncs with the host: stay eager, still correct
            warn(f"CUDA graph capture of {self.name} failed, running it eagerly ({error})")
            self.enabled = False
            return self.fn()  # the failed capture executed nothing, so do the work now
        finally:
            gc.enable()
        self._graph, self._outputs = graph, outputs
        graph.replay()  # the capture only recorded the work; this call still has to do it
        return outputs

    def _first_call(self) -> Any:
        """Run fn once; if compiling it fails (no compiler, an unsupported op), warn and stay eager. The
        compiler fails before the function's work runs, so the eager call does that work once."""
        if self.fn is self._eager:
            return self.fn()
        try:
            return self.fn()
        except torch._dynamo.exc.BackendCompilerFailed as error:
            # "backend='inductor' raised:" and, on the next line, what it raised
            reason = " ".join(line.strip() for line in str(error).strip().splitlines()[:2])[:300]
            warn(f"torch.compile of {self.name} failed, running it uncompiled ({reason})")
            self.fn = self._eager
            return self.fn()
