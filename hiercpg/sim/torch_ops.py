"""Warp kernels as torch custom ops: launched on torch's current stream, so they order with torch's own
ops, are recorded into the env's captured CUDA graphs, and sit inside torch.compile'd blocks as opaque
ops (no graph break). The same op runs on warp's CPU device."""

from __future__ import annotations

import torch
import warp as wp


def launch(kernel: wp.Kernel, dim: tuple[int, ...], inputs: list, device: torch.device) -> None:
    """Launch `kernel` over `dim` on the device of `device`, on torch's current stream there; tensors in
    `inputs` are handed over as zero-copy warp arrays (contiguous float32/int32 expected)."""
    wp.init()  # a no-op once warp runs (the simulation starts it)
    args = [wp.from_torch(a) if isinstance(a, torch.Tensor) else a for a in inputs]
    stream = wp.stream_from_torch(torch.cuda.current_stream(device)) if device.type == "cuda" else None
    wp.launch(kernel, dim=dim, inputs=args, device=wp.device_from_torch(device), stream=stream)
