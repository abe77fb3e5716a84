"""Warp kernels as torch custom ops: launched on torch's current stream, so they order with torch's own
ops, are recorded into the env's captured CUDA graphs, and sit inside torch.compile'd blocks as opaque
ops (no graph break). The same op runs on warp's CPU device."""

from __future__ import annotations

import torch
import warp as wp

_wrapped_streams: dict[int, wp.Stream] = {}


def _warp_stream(device: torch.device, wp_device: wp.Device) -> wp.Stream:
    """Warp's handle on torch's current stream on `device` (warp's `wp_device`).

    A warp Stream made from a torch stream unregisters that CUDA stream from warp when it is garbage
    collected, even when it is warp's own device stream (which the simulation gives torch): warp's next
    graph capture then fails with "unknown stream". So warp's own stream is used as is, and any other
    torch stream is wrapped once and kept.
    """
    torch_stream = torch.cuda.current_stream(device)
    own = wp.get_stream(wp_device)
    if torch_stream.cuda_stream == own.cuda_stream:
        return own
    if torch_stream.cuda_stream not in _wrapped_streams:
        _wrapped_streams[torch_stream.cuda_stream] = wp.stream_from_torch(torch_stream)
    return _wrapped_streams[torch_stream.cuda_stream]


def launch(kernel: wp.Kernel, dim: tuple[int, ...], inputs: list, device: torch.device) -> None:
    """Launch `kernel` over `dim` on the device of `device`, on torch's current stream there; tensors in
    `inputs` are handed over as zero-copy warp arrays (contiguous float32/int32 expected)."""
    wp.init()  # a no-op once warp runs (the simulation starts it)
    args = [wp.from_torch(a) if isinstance(a, torch.Tensor) else a for a in inputs]
    wp_device = wp.device_from_torch(device)
    stream = _warp_stream(device, wp_device) if device.type == "cuda" else None
    wp.launch(kernel, dim=dim, inputs=args, device=wp_device, stream=stream)
