"""Device selection shared by every entry point (CUDA if present, else warp's CPU device)."""

from __future__ import annotations

import contextlib
import os
import sys

import torch
import warp as wp


@contextlib.contextmanager
def _native_stderr_silenced():
    """Silence stderr at the file-descriptor level (warp's native library prints there directly)."""
    sys.stderr.flush()
    saved = os.dup(2)
    devnull = os.open(os.devnull, os.O_WRONLY)
    try:
        os.dup2(devnull, 2)
        yield
    finally:
        os.dup2(saved, 2)
        os.close(saved)
        os.close(devnull)


def init_warp() -> None:
    """wp.init(), without warp's "Could not find or load the NVIDIA CUDA driver" line on a machine where
    torch sees no GPU either (there the CPU is the expected device, not a problem to report)."""
    if torch.cuda.is_available():
        wp.init()
        return
    with _native_stderr_silenced():
        wp.init()


def resolve_device(requested: str | None = None) -> str:
    """Return a device string usable by both torch and warp ("cuda:N" or "cpu").

    None or "auto" picks CUDA when torch and warp both see a GPU, else the CPU. An explicit CUDA
    request on a machine without a GPU raises ValueError with a one-line reason.
    """
    init_warp()
    if requested in (None, "auto"):
        return "cuda:0" if torch.cuda.is_available() and wp.is_cuda_available() else "cpu"
    if requested == "cpu":
        return "cpu"
    if requested.startswith("cuda"):
        if not (torch.cuda.is_available() and wp.is_cuda_available()):
            raise ValueError(f"device '{requested}' was requested but no CUDA GPU is visible")
        index = int(requested.partition(":")[2] or 0)
        if index >= torch.cuda.device_count():
            raise ValueError(f"device '{requested}' does not exist ({torch.cuda.device_count()} GPU(s) visible)")
        return f"cuda:{index}"
    raise ValueError(f"unknown device '{requested}' (use cpu, cuda or cuda:N)")
