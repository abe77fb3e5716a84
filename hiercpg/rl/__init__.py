"""Training configuration and the rsl_rl runner glue (run folders, safe checkpoints)."""
