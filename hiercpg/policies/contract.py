"""A policy's contract: what it was trained against beyond its sizes."""

from __future__ import annotations

from hiercpg.policies.action_map import ActionMap


def policy_contract(action_map: ActionMap, height_scan) -> dict:
    """Its action map and height scan (anything with x, y point tuples, or None). Saved with every checkpoint
    and actor file; loading a policy into an env with another contract is refused."""
    scan = None if height_scan is None else {"x": list(height_scan.x), "y": list(height_scan.y)}
    return {"action_map": action_map.describe(), "height_scan": scan}
