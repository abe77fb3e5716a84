"""Environments: the base legged env, its configuration, and the A1 tasks."""
