"""Controllers that turn a goal or a plan into Maze2D actions."""
