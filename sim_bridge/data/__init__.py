"""Offline datasets: Maze2D by the shortest-path expert, locomotion from the behaviour policies,
stacking from the scripted demonstrator; D4RL key names, verified loading, Minari export."""
