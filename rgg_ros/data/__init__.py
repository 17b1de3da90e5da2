"""Training data for the diffusion planner: goal-conditioned windows cut from offline datasets."""
