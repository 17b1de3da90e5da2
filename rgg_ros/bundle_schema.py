"""What a valid bundle ``config.json`` holds: every field's type and range, checked before use.

A bundle's config rebuilds a network and sets how plans are scaled into the world, so a value out
of range does not fail loudly later: a NaN normalizer bound plans NaN, an unknown env has no walls
to check. Each check raises :class:`FieldError` naming the field by its path in the config
(``model.normalizer.mins[2]``); the loader adds the file name.
"""
from __future__ import annotations

import math
import re

from rgg_ros.tasks.families import family_of, known_env

DIFFUSER_KIND = "diffuser"
GAP_KIND = "gap_predictor"
DISCRIMINATOR_KIND = "discriminator"  # a gap-predictor network trained as a real-vs-generated classifier
VALUE_KIND = "value_function"  # J_phi of value-guided sampling, beside a diffusion bundle (`<bundle>-value`)
PAIR_CLASSIFIER_KIND = "pair_classifier"  # the stacked-pair classifier of conditional stacking (`<bundle>-pairs`)
KINDS = (DIFFUSER_KIND, GAP_KIND, DISCRIMINATOR_KIND, VALUE_KIND, PAIR_CLASSIFIER_KIND)
WEIGHT_DTYPES = ("float32", "float16", "bfloat16", "float64")
NORMALIZER_KINDS = ("limits", "gaussian")
GAP_MID_BLOCKS = 2  # the gap predictor's two trainable mid blocks, one divisor each
_SHA256 = re.compile(r"[0-9a-f]{64}")
# The largest sizes the code serves: a bundle asking for more is refused by the field that asks,
# before anything is allocated (a forged horizon of 1e9 would otherwise grow the planner past 10 GB
# at its first plan). Every shipped model lies far inside: at most 96 knots, width 64, 4 levels,
# T 64, 39 state dims.
LIMITS = {"knots": 4096, "horizon": 1 << 16, "transition_dim": 1024, "unet.dim": 512, "unet.levels": 8,
          "unet.dim_mult": 64, "unet.channels": 4096, "unet.kernel_size": 31, "n_timesteps": 10_000}


class FieldError(ValueError):
    """One config field is missing, of the wrong type or out of range."""

    def __init__(self, field: str, problem: str):
        super().__init__(f"{field or 'the config'}: {problem}")
        self.field, self.problem = field, problem


# ---------------------------------------------------------------------- scalar checks
def _is_int(v) -> bool:
    return isinstance(v, int) and not isinstance(v, bool)


def _is_number(v) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def int_at_least(v, minimum: int, field: str, maximum: int | None = None) -> int:
    if not _is_int(v) or v < minimum:
        raise FieldError(field, f"must be an integer >= {minimum}, got {v!r}")
    if maximum is not None and v > maximum:
        raise FieldError(field, f"is {v}, more than the {maximum} this planner serves")
    return v


def finite_number(v, field: str, minimum: float | None = None, positive: bool = False) -> float:
    if not _is_number(v) or not math.isfinite(v):
        raise FieldError(field, f"must be a finite number, got {v!r}")
    if positive and v <= 0:
        raise FieldError(field, f"must be > 0, got {v!r}")
    if minimum is not None and v < minimum:
        raise FieldError(field, f"must be >= {minimum}, got {v!r}")
    return float(v)


def boolean(v, field: str) -> bool:
    if not isinstance(v, bool):
        raise FieldError(field, f"must be true or false, got {v!r}")
    return v


def sha256_hex(v, field: str) -> str:
    if not isinstance(v, str) or not _SHA256.fullmatch(v):
        raise FieldError(field, f"must be a sha256 (64 lowercase hex digits), got {v!r}")
    return v


def _child(field: str, key: str) -> str:
    return f"{field}.{key}" if field else key


def fields(d, field: str, required: set[str], optional: set[str] = frozenset()) -> dict:
    """``d`` as a dict holding every required key and no key outside required | optional."""
    if not isinstance(d, dict):
        raise FieldError(field, f"must be an object, got {type(d).__name__}")
    missing = sorted(required - set(d))
    if missing:
        raise FieldError(_child(field, missing[0]), "is missing")
    unknown = sorted(set(d) - required - set(optional))
    if unknown:
        raise FieldError(_child(field, unknown[0]), f"is not a known field (known: {', '.join(sorted(required | set(optional)))})")
    return d


def number_list(v, length: int, field: str) -> list[float]:
    if not isinstance(v, list) or len(v) != length:
        raise FieldError(field, f"must be a list of {length} numbers, got {v!r}")
    return [finite_number(x, f"{field}[{i}]") for i, x in enumerate(v)]


def first_non_finite(obj, field: str = "") -> str | None:
    """Path of the first NaN or infinite number anywhere in a parsed JSON value, else None."""
    if isinstance(obj, float) and not math.isfinite(obj):
        return field or "the config"
    items = obj.items() if isinstance(obj, dict) else enumerate(obj) if isinstance(obj, list) else ()
    for k, v in items:
        found = first_non_finite(v, f"{field}[{k}]" if isinstance(k, int) else _child(field, str(k)))
        if found:
            return found
    return None


# ---------------------------------------------------------------------- the model sections
def check_normalizer(norm: dict, dims: int, field: str) -> None:
    kind = norm.get("kind") if isinstance(norm, dict) else None
    if kind not in NORMALIZER_KINDS:
        raise FieldError(f"{field}.kind", f"must be one of {NORMALIZER_KINDS}, got {kind!r}")
    if kind == "limits":
        fields(norm, field, {"kind", "mins", "maxs"})
        lo = number_list(norm["mins"], dims, f"{field}.mins")
        hi = number_list(norm["maxs"], dims, f"{field}.maxs")
        for i, (a, b) in enumerate(zip(lo, hi)):
            if not a < b:  # an empty range maps every value of the dimension to one point
                raise FieldError(f"{field}.mins[{i}]", f"must be < maxs[{i}], got {a!r} >= {b!r}")
    else:
        fields(norm, field, {"kind", "mean", "std"})
        number_list(norm["mean"], dims, f"{field}.mean")
        for i, s in enumerate(number_list(norm["std"], dims, f"{field}.std")):
            if s <= 0:
                raise FieldError(f"{field}.std[{i}]", f"must be > 0, got {s!r}")


def check_diffuser_model(model: dict, field: str = "model") -> None:
    """The fields of a DiffuserConfig.to_dict(), as a bundle or a training run holds them."""
    m = fields(model, field, {"env", "horizon", "stride", "observation_dim", "action_dim",
                                           "unet", "diffusion", "normalizer"})
    if not known_env(m["env"]):
        try:
            family_of(str(m["env"]))
        except ValueError as e:
            raise FieldError(f"{field}.env", str(e)) from None
    horizon = int_at_least(m["horizon"], 1, f"{field}.horizon", LIMITS["horizon"])
    stride = int_at_least(m["stride"], 1, f"{field}.stride", horizon)
    if horizon % stride:
        raise FieldError(f"{field}.horizon", f"{horizon} is not a multiple of stride {stride}")
    if horizon // stride > LIMITS["knots"]:
        raise FieldError(f"{field}.horizon", f"{horizon} / stride {stride} = {horizon // stride} planned states, "
                                             f"more than the {LIMITS['knots']} this planner serves")
    obs = int_at_least(m["observation_dim"], 1, f"{field}.observation_dim", LIMITS["transition_dim"])
    act = int_at_least(m["action_dim"], 0, f"{field}.action_dim", LIMITS["transition_dim"] - obs)

    u = fields(m.get("unet"), f"{field}.unet", {"dim", "dim_mults", "kernel_size", "groups"})
    dim = int_at_least(u["dim"], 1, f"{field}.unet.dim", LIMITS["unet.dim"])
    mults = u["dim_mults"]
    if not isinstance(mults, list) or not mults:
        raise FieldError(f"{field}.unet.dim_mults", f"must be a non-empty list of integers, got {mults!r}")
    if len(mults) > LIMITS["unet.levels"]:
        raise FieldError(f"{field}.unet.dim_mults", f"has {len(mults)} levels, more than the "
                                                    f"{LIMITS['unet.levels']} this planner serves")
    for i, x in enumerate(mults):
        int_at_least(x, 1, f"{field}.unet.dim_mults[{i}]", LIMITS["unet.dim_mult"])
        if dim * x > LIMITS["unet.channels"]:
            raise FieldError(f"{field}.unet.dim_mults[{i}]", f"gives {dim * x} channels, more than the "
                                                             f"{LIMITS['unet.channels']} this planner serves")
    kernel = int_at_least(u["kernel_size"], 1, f"{field}.unet.kernel_size", LIMITS["unet.kernel_size"])
    if kernel % 2 != 1:
        raise FieldError(f"{field}.unet.kernel_size", f"must be odd to keep the horizon, got {kernel}")
    groups = int_at_least(u["groups"], 1, f"{field}.unet.groups")
    for i, x in enumerate(mults):
        if (dim * x) % groups:
            raise FieldError(f"{field}.unet.groups", f"{groups} does not divide level {i}'s {dim * x} channels")
    factor = 2 ** (len(mults) - 1)
    if (horizon // stride) % factor:
        raise FieldError(f"{field}.horizon", f"{horizon // stride} planned states (horizon / stride) are not "
                                             f"divisible by {factor}, the U-Net's downsampling")

    d = fields(m.get("diffusion"), f"{field}.diffusion",
                {"n_timesteps", "predict_epsilon", "clip_denoised", "action_weight", "loss_discount"})
    int_at_least(d["n_timesteps"], 1, f"{field}.diffusion.n_timesteps", LIMITS["n_timesteps"])
    boolean(d["predict_epsilon"], f"{field}.diffusion.predict_epsilon")
    boolean(d["clip_denoised"], f"{field}.diffusion.clip_denoised")
    finite_number(d["action_weight"], f"{field}.diffusion.action_weight", minimum=0.0)
    finite_number(d["loss_discount"], f"{field}.diffusion.loss_discount", positive=True)

    check_normalizer(m["normalizer"], obs + act, f"{field}.normalizer")


def check_gap_model(model: dict, field: str = "model") -> None:
    m = fields(model, field, {"gap_predictor", "diffusion_bundle_sha256"})
    g = fields(m.get("gap_predictor"), f"{field}.gap_predictor", {"mid_divisors", "head_hidden_div"}, {"train_backbone"})
    divs = g["mid_divisors"]
    if not isinstance(divs, list) or len(divs) != GAP_MID_BLOCKS:
        raise FieldError(f"{field}.gap_predictor.mid_divisors", f"must be a list of {GAP_MID_BLOCKS} integers, got {divs!r}")
    for i, x in enumerate(divs):
        int_at_least(x, 1, f"{field}.gap_predictor.mid_divisors[{i}]")
    int_at_least(g["head_hidden_div"], 1, f"{field}.gap_predictor.head_hidden_div")
    if "train_backbone" in g:
        boolean(g["train_backbone"], f"{field}.gap_predictor.train_backbone")
    sha256_hex(m["diffusion_bundle_sha256"], f"{field}.diffusion_bundle_sha256")


def check_value_model(model: dict, field: str = "model") -> None:
    m = fields(model, field, {"value_function", "unet", "transition_dim", "horizon", "plan_space_sha256"})
    v = fields(m.get("value_function"), f"{field}.value_function",
               {"mid_divisors", "head_hidden_div", "discount", "termination_penalty", "target_mean", "target_std"})
    divs = v["mid_divisors"]
    if not isinstance(divs, list) or len(divs) != GAP_MID_BLOCKS:
        raise FieldError(f"{field}.value_function.mid_divisors", f"must be a list of {GAP_MID_BLOCKS} integers, got {divs!r}")
    for i, x in enumerate(divs):
        int_at_least(x, 1, f"{field}.value_function.mid_divisors[{i}]")
    int_at_least(v["head_hidden_div"], 1, f"{field}.value_function.head_hidden_div")
    discount = finite_number(v["discount"], f"{field}.value_function.discount", positive=True)
    if discount > 1:
        raise FieldError(f"{field}.value_function.discount", f"must be <= 1, got {discount!r}")
    finite_number(v["termination_penalty"], f"{field}.value_function.termination_penalty")
    finite_number(v["target_mean"], f"{field}.value_function.target_mean")
    finite_number(v["target_std"], f"{field}.value_function.target_std", positive=True)
    u = fields(m.get("unet"), f"{field}.unet", {"dim", "dim_mults", "kernel_size", "groups"})
    int_at_least(u["dim"], 1, f"{field}.unet.dim")
    if not isinstance(u["dim_mults"], list) or not u["dim_mults"]:
        raise FieldError(f"{field}.unet.dim_mults", f"must be a non-empty list of integers, got {u['dim_mults']!r}")
    for i, x in enumerate(u["dim_mults"]):
        int_at_least(x, 1, f"{field}.unet.dim_mults[{i}]")
    int_at_least(u["kernel_size"], 1, f"{field}.unet.kernel_size")
    int_at_least(u["groups"], 1, f"{field}.unet.groups")
    int_at_least(m["transition_dim"], 1, f"{field}.transition_dim")
    int_at_least(m["horizon"], 1, f"{field}.horizon")
    sha256_hex(m["plan_space_sha256"], f"{field}.plan_space_sha256")


def check_pair_classifier_model(model: dict, field: str = "model") -> None:
    m = fields(model, field, {"pair_classifier", "plan_space_sha256"})
    c = fields(m.get("pair_classifier"), f"{field}.pair_classifier", {"state_dim", "hidden_dims", "time_dim", "knot"})
    int_at_least(c["state_dim"], 1, f"{field}.pair_classifier.state_dim")
    if not isinstance(c["hidden_dims"], list) or not c["hidden_dims"]:
        raise FieldError(f"{field}.pair_classifier.hidden_dims", f"must be a non-empty list of integers, "
                                                                 f"got {c['hidden_dims']!r}")
    for i, x in enumerate(c["hidden_dims"]):
        int_at_least(x, 1, f"{field}.pair_classifier.hidden_dims[{i}]")
    int_at_least(c["time_dim"], 4, f"{field}.pair_classifier.time_dim")
    if not isinstance(c["knot"], int) or isinstance(c["knot"], bool):
        raise FieldError(f"{field}.pair_classifier.knot", f"must be an integer, got {c['knot']!r}")
    sha256_hex(m["plan_space_sha256"], f"{field}.plan_space_sha256")


MODEL_CHECKS = {DIFFUSER_KIND: check_diffuser_model, GAP_KIND: check_gap_model, DISCRIMINATOR_KIND: check_gap_model,
                VALUE_KIND: check_value_model, PAIR_CLASSIFIER_KIND: check_pair_classifier_model}


# ---------------------------------------------------------------------- the whole config
def check_weights_entry(w: dict) -> None:
    w = fields(w, "weights", {"file", "dtype", "sha256"})
    name = w["file"]
    # a bare file name: the weights live in the bundle's own folder, nowhere else
    if not isinstance(name, str) or not name or name in (".", "..") or "/" in name or "\\" in name or "\0" in name:
        raise FieldError("weights.file", f"must be a file name inside the bundle folder, got {name!r}")
    if w["dtype"] not in WEIGHT_DTYPES:
        raise FieldError("weights.dtype", f"must be one of {WEIGHT_DTYPES}, got {w['dtype']!r}")
    sha256_hex(w["sha256"], "weights.sha256")


def check_bundle_config(config: dict, format_name: str, hash_field: str, signed: bool = True) -> None:
    """Every field of a parsed ``config.json`` (``signed=False``: one about to be signed, without
    ``hash_field`` yet); raises FieldError naming the first bad one."""
    if not isinstance(config, dict):
        raise FieldError("", f"must be an object, got {type(config).__name__}")
    bad = first_non_finite(config)
    if bad:
        raise FieldError(bad, "is NaN or infinite")
    fields(config, "", {"format", "kind", "model", "weights"} | ({hash_field} if signed else set()),
           {"training", "metrics"})
    if config["format"] != format_name:
        raise FieldError("format", f"is {config['format']!r}, expected {format_name!r}")
    if config["kind"] not in KINDS:
        raise FieldError("kind", f"must be one of {KINDS}, got {config['kind']!r}")
    check_weights_entry(config["weights"])
    MODEL_CHECKS[config["kind"]](config["model"])
    for key in ("training", "metrics"):
        if key in config and not isinstance(config[key], dict):
            raise FieldError(key, f"must be an object, got {type(config[key]).__name__}")
    threshold = config.get("metrics", {}).get("gap_threshold")
    if threshold is not None:   # b of the test gap > b: a gap is a distance, so b <= 0 refuses every plan
        finite_number(threshold, "metrics.gap_threshold", positive=True)
    if signed:
        sha256_hex(config[hash_field], hash_field)
