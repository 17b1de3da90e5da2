"""Closed-loop evaluation of planners in the simulators, as the paper evaluates them."""
