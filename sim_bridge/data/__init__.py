"""Offline Maze2D datasets: collection by the expert, D4RL key names, verified loading."""
