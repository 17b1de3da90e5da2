"""Committed behaviour policies: ``<env>-<role>/`` folders of plain weights (see
sim_bridge.controllers.mlp_policy), each with the results.json of the run that made it."""
from pathlib import Path

POLICIES_DIR = Path(__file__).resolve().parent
