"""Checkpoint files: atomic writes, safe loads (no code runs on load), and legged_gym-style lookup."""

from __future__ import annotations

import os
import pickle
import re
import tempfile
from pathlib import Path

import torch

from hiercpg.cli import first_line


class CheckpointError(ValueError):
    """A checkpoint is missing, unsafe, corrupt or made for another task."""


def save_atomic(obj: dict, path: str | Path) -> None:
    """torch.save to a temporary file in the same folder, then rename: a crash never leaves half a file. The
    file gets the permissions of any new file (mkstemp's are 0600)."""
    path = Path(path)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    os.close(fd)
    try:
        torch.save(obj, tmp)
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def load_tensors(path: str | Path, map_location: str = "cpu") -> object:
    """torch.load(weights_only=True): tensors and plain containers only, so loading runs no foreign code."""
    path = Path(path)
    if not path.is_file():
        raise CheckpointError(f"checkpoint '{path}' does not exist")
    if _is_torchscript(path):
        raise CheckpointError(
            f"'{path}' is an exported TorchScript controller (hiercpg.export); give the actor or model_<N>.pt "
            "it was exported from, or run the export with python -m hiercpg.sim2sim --policy <its folder>"
        )
    try:
        return torch.load(path, map_location=map_location, weights_only=True)
    except pickle.UnpicklingError as error:
        reason = first_line(error, limit=None) or "unsafe content"
        raise CheckpointError(f"refusing to load '{path}': not a plain-tensor checkpoint ({reason})") from None
    except Exception as error:  # corrupt zip, truncated file, wrong format: the first line, shortened
        reason = first_line(error)
        raise CheckpointError(
            f"cannot read checkpoint '{path}' (truncated or not a torch file): {type(error).__name__}: {reason}"
        ) from None


def _is_torchscript(path: Path) -> bool:
    """A TorchScript archive (torch.jit.save) holds code/ and constants.pkl beside its data."""
    import zipfile

    if not zipfile.is_zipfile(path):
        return False
    with zipfile.ZipFile(path) as archive:
        names = archive.namelist()
    return any(name.endswith("/constants.pkl") for name in names) and any("/code/" in name for name in names)


def load_safe(path: str | Path, map_location: str = "cpu") -> dict:
    """A training checkpoint or actor file (with actor_state_dict), loaded without unpickling code."""
    data = load_tensors(path, map_location)
    if not isinstance(data, dict) or "actor_state_dict" not in data:
        raise CheckpointError(f"'{path}' is not a hiercpg/rsl_rl checkpoint (no actor_state_dict)")
    return data


def check_compatible(data: dict, path: str | Path, task: str, num_obs: int, num_actions: int) -> None:
    """Raise CheckpointError unless the checkpoint was made for this task's observation/action sizes."""
    info = data.get("infos") or {}
    saved_task = info.get("task")
    if saved_task is not None and saved_task != task:
        raise CheckpointError(f"checkpoint '{path}' is for task '{saved_task}', not '{task}' (add --task {saved_task})")
    weights = [v for k, v in data["actor_state_dict"].items() if k.startswith("mlp.") and k.endswith(".weight")]
    if not weights:
        raise CheckpointError(f"checkpoint '{path}' has no MLP actor weights")
    saved_obs, saved_act = info.get("num_obs"), info.get("num_actions")
    if saved_obs is None or saved_act is None:  # older files: the sizes of the MLP's first and last layers
        saved_obs, saved_act = weights[0].shape[1], weights[-1].shape[0]
    if saved_obs != num_obs or saved_act != num_actions:
        raise CheckpointError(
            f"checkpoint '{path}' has observation/action sizes {saved_obs}/{saved_act}; "
            f"task '{task}' needs {num_obs}/{num_actions}"
        )


def widen_inputs(state: dict[str, torch.Tensor], num_obs: int, source: str | Path) -> dict[str, torch.Tensor]:
    """An actor or critic state of fewer observations made to take num_obs: the new inputs are the last ones, their
    first-layer weights start at zero and their normaliser at mean 0, std 1, so the network computes what it did.
    For a task that appends observation terms to the one a policy was trained on (train.py --widen_obs)."""
    normaliser_fills = {"obs_normalizer._mean": 0.0, "obs_normalizer._var": 1.0, "obs_normalizer._std": 1.0}
    if any(key not in state for key in ("mlp.0.weight", *normaliser_fills)):
        raise CheckpointError(f"'{source}' has no MLP with an observation normaliser to widen")
    weight = state["mlp.0.weight"]
    extra = num_obs - weight.shape[1]
    if extra < 0:
        raise CheckpointError(f"'{source}' takes {weight.shape[1]} observations, more than the task's {num_obs}")
    widened = dict(state)
    widened["mlp.0.weight"] = torch.cat([weight, weight.new_zeros(weight.shape[0], extra)], dim=1)
    for key, fill in normaliser_fills.items():
        widened[key] = torch.cat([state[key], state[key].new_full((*state[key].shape[:-1], extra), fill)], dim=-1)
    return widened


def widen_actor(data: dict, num_obs: int, source: str | Path) -> dict:
    """A checkpoint or actor file (load_safe) with its actor widened to num_obs (widen_inputs) and its recorded
    observation size with it."""
    infos = {**(data.get("infos") or {}), "num_obs": num_obs}
    return {**data, "actor_state_dict": widen_inputs(data["actor_state_dict"], num_obs, source), "infos": infos}


def check_contract(data: dict, path: str | Path, contract: dict | None) -> None:
    """Refuse a policy trained for other action ranges or another height scan than the env's (same sizes,
    other meaning). Files from before contracts were recorded carry none and are taken as they are."""
    import json

    saved = (data.get("infos") or {}).get("contract")
    if contract is None or saved is None:
        return
    normal = {key: json.loads(json.dumps(value)) for key, value in saved.items()}
    wanted = json.loads(json.dumps(contract))
    differs = sorted(key for key in wanted if normal.get(key) != wanted[key])
    if differs:
        raise CheckpointError(
            f"checkpoint '{path}' was trained with another {' and '.join(differs)} than this env's "
            f"(saved {', '.join(f'{k}={normal.get(k)}' for k in differs)})"[:600]
        )


def _saved_part(path: str | Path, key: str, missing: str, map_location: str) -> dict[str, torch.Tensor]:
    """One non-empty dict of a checkpoint file (the critic, the curriculum levels), or a CheckpointError."""
    data = load_tensors(path, map_location)
    state = data.get(key) if isinstance(data, dict) else None
    if not state:
        raise CheckpointError(f"'{path}' holds no {missing}; give a model_<N>.pt or an export --critic_out file")
    return state


def critic_state(path: str | Path, map_location: str = "cpu") -> dict[str, torch.Tensor]:
    """The critic's state dict in a training checkpoint or a critic file of hiercpg.export (actor files hold
    none)."""
    return _saved_part(path, "critic_state_dict", "critic (an exported actor file?)", map_location)


def curriculum_state(path: str | Path, map_location: str = "cpu") -> dict[str, torch.Tensor]:
    """The terrain curriculum's levels saved in a training checkpoint or a critic file of hiercpg.export."""
    return _saved_part(path, "env_state", "curriculum levels (not a curriculum task's file?)", map_location)


def checkpoint_from_flags(log_root: Path, load_run: str | None, checkpoint: str | None) -> Path:
    """legged_gym's --load_run/--checkpoint: a checkpoint path as is, else a model number in a run folder."""
    if checkpoint and not checkpoint.lstrip("-").isdigit():
        return Path(checkpoint)
    return find_checkpoint(log_root, load_run, int(checkpoint) if checkpoint else None)


_MODEL_RE = re.compile(r"^model_(\d+)\.pt$")


def find_checkpoint(log_root: Path, load_run: str | None, checkpoint: int | None) -> Path:
    """legged_gym's lookup: run folder (default: the newest), then model_<N>.pt (default: the highest N)."""
    if not log_root.is_dir():
        raise CheckpointError(f"no runs under '{log_root}' to resume from")
    runs = sorted(p for p in log_root.iterdir() if p.is_dir())
    if not runs:
        raise CheckpointError(f"no runs under '{log_root}' to resume from")
    if load_run in (None, "-1"):
        # The newest run that holds a checkpoint: an interrupted start leaves a folder with config.json only.
        with_models = [r for r in runs if any(_MODEL_RE.match(p.name) for p in r.iterdir())]
        if not with_models:
            raise CheckpointError(f"no run under '{log_root}' holds a model_<N>.pt checkpoint")
        run = with_models[-1]
        if run != runs[-1]:
            print(f"hiercpg: the newest run with a checkpoint is {run.name} (newer folders hold none)", flush=True)
    else:
        run = log_root / load_run
        if not run.is_dir():
            raise CheckpointError(f"run '{load_run}' not found under '{log_root}'")
    models = {int(m.group(1)): p for p in run.iterdir() if (m := _MODEL_RE.match(p.name))}
    if not models:
        raise CheckpointError(f"run '{run}' holds no model_<N>.pt checkpoints")
    if checkpoint in (None, -1):
        return models[max(models)]
    if checkpoint not in models:
        raise CheckpointError(f"run '{run}' has no model_{checkpoint}.pt (has {sorted(models)})")
    return models[checkpoint]
