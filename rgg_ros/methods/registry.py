"""The one method registry: each planning method's name, what it needs, its default candidate
count, whether the planner node serves it, and the module that builds it.

Adding a method is one row here and its own module (which exposes ``build(name, ctx)``); no caller
changes. A method that lives outside the product (a research baseline, a user's own) is a plugin
instead: a ``MethodSpec`` named in the ``rgg_ros.methods`` entry-point group of its package's
setup.py (``dg = rgg_ros.research.discriminator_method:SPEC``), loaded by name only when asked for,
so the product never imports it. Plain python: no torch, no ROS.
"""
from __future__ import annotations

import importlib
from dataclasses import dataclass
from importlib.metadata import entry_points

# What a method may need at planning time
GAP_PREDICTOR = "gap_predictor"   # a `<bundle>-gap` bundle (or one named explicitly)
DATASET = "dataset"               # the real data, for rankings by the data manifold
DISCRIMINATOR = "discriminator"   # a `<bundle>-dg` real-vs-generated classifier
VALUE_FUNCTION = "value_function"  # J_phi (a `<bundle>-value` bundle), on a value domain (locomotion)


@dataclass(frozen=True)
class MethodSpec:
    name: str
    module: str                       # exposes build(name, ctx) -> a Selection
    summary: str
    needs: frozenset = frozenset()
    default_candidates: int = 8       # candidates per plan when the config says 0
    served: bool = True               # offered by the planner node (False: evaluation baselines)
    guided: bool = False              # changes the sampling (a guide), not only the choice
    value_needs: frozenset = frozenset()  # needed besides ``needs`` on a value-guided domain

    def needs_on(self, value_domain: bool) -> frozenset:
        """What the method needs on a domain whose reference planner is value-guided or not."""
        return self.needs | (self.value_needs if value_domain else frozenset())

    def build(self, ctx):
        return importlib.import_module(self.module).build(self.name, ctx)


METHODS: dict[str, MethodSpec] = {s.name: s for s in (
    MethodSpec("diffuser", "rgg_ros.methods.diffuser", "unguided Diffuser: the first sample; on a value domain "
               "value-guided Diffuser (grad J before each step), highest J kept", default_candidates=1,
               value_needs=frozenset({VALUE_FUNCTION})),
    MethodSpec("rgg", "rgg_ros.methods.rgg", "restoration gap guidance (eq. rgg), lowest predicted gap kept; on a "
               "value domain grad (J - beta G), highest J - beta G kept",
               needs=frozenset({GAP_PREDICTOR}), guided=True, value_needs=frozenset({VALUE_FUNCTION})),
    MethodSpec("rgg+", "rgg_ros.methods.rgg", "RGG with the attribution TV term (eq. rgg+)",
               needs=frozenset({GAP_PREDICTOR}), guided=True, value_needs=frozenset({VALUE_FUNCTION})),
    MethodSpec("gap-rank", "rgg_ros.methods.ranking", "unguided samples, lowest measured restoration gap kept"),
    MethodSpec("batch-gap", "rgg_ros.methods.ranking",
               "unguided samples, lowest gap at t_hat = 1 against the other candidates kept"),
    MethodSpec("realism", "rgg_ros.methods.ranking", "unguided samples, most real by the data manifold kept",
               needs=frozenset({DATASET}), served=False),
    MethodSpec("rarity", "rgg_ros.methods.ranking", "unguided samples, least rare by the data manifold kept",
               needs=frozenset({DATASET}), served=False),
    MethodSpec("knn", "rgg_ros.methods.ranking", "unguided samples, closest to the real windows kept",
               needs=frozenset({DATASET}), served=False),
)}
PLUGIN_GROUP = "rgg_ros.methods"   # entry points naming a MethodSpec each

# Weakest to strongest of the served methods that need a predictor or not; the node's default
# method is PlannerConfig's, this order only lists them.
SERVED = tuple(name for name, spec in METHODS.items() if spec.served)


def plugin_names() -> tuple[str, ...]:
    """Methods installed as plugins (entry points of ``PLUGIN_GROUP``), not loaded."""
    return tuple(sorted(ep.name for ep in entry_points(group=PLUGIN_GROUP) if ep.name not in METHODS))


def method_names() -> tuple[str, ...]:
    """Every method a planner can be built with: the table's, then the plugins'."""
    return tuple(METHODS) + plugin_names()


def method_spec(name: str) -> MethodSpec:
    if name in METHODS:
        return METHODS[name]
    found = [ep for ep in entry_points(group=PLUGIN_GROUP) if ep.name == name]
    if not found:
        raise ValueError(f"unknown method {name!r}; expected one of {', '.join(method_names())}")
    spec = found[0].load()
    if not isinstance(spec, MethodSpec) or spec.name != name:
        raise ValueError(f"method plugin {found[0].value!r} is not a MethodSpec named {name!r}")
    return spec


def candidates_for(name: str, n_samples: int) -> int:
    """n_samples, or the method's default when it is 0."""
    return n_samples or method_spec(name).default_candidates
