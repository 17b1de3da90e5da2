"""Training loops with atomic checkpoints and exact resume."""
