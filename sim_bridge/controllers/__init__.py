"""Controllers that turn a goal or a plan into actions: the Maze2D shortest-path expert, the
scripted stacking demonstrator, the locomotion behaviour policies and their rollouts."""
