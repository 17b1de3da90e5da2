"""Behaviour policies for the locomotion datasets: SAC training (torch, stable-baselines3) and the
export of its actor to a plain policy folder that sim_bridge evaluates with numpy."""
