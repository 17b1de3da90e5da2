"""The nine D4RL-style locomotion datasets: our Diffuser / RGG / RGG+ beside the paper's.

python scripts/locomotion_table.py [--results results/locomotion] [--data data]

For each dataset and method, the result is the `rgg eval` JSON in --results whose planner
configuration is that method's default for the dataset (``planner_defaults``: what the node and
`rgg eval` use unless told otherwise; ``--previous-defaults``: those before the official code's
were made the defaults), on the episode seeds asked for (``--seed``: 0 is the protocol's 0-14, 100
the held-out 100-114), so studies of other settings beside it are not picked up. Where several
runs qualify, ``preference`` decides, by an explicit order, never by file-name order.
The behaviour column is the dataset's mean episode score (its sidecar under --data, where the
dataset was generated here) and, for medium, the medium policy's deterministic score (committed).
"""
import argparse
import json
from dataclasses import asdict
from pathlib import Path

from rgg_ros.bundle import bundle_hash, shipped_bundles
from rgg_ros.domains import domain_for
from rgg_ros.planner_config import SelectionConfig
from rgg_ros.reproduce.paper import PAPER_SCORES as PAPER
from sim_bridge.policies import POLICIES_DIR

ROBOTS = ("halfcheetah", "hopper", "walker2d")
KINDS = ("medium-expert", "medium", "medium-replay")
METHODS = ("diffuser", "rgg", "rgg+")


# guidance settings a method does not read (its result may record any value for them)
# (the pick: Diffuser keeps the highest J, and with lambda 0 RGG's two picks are one)
UNUSED = {"diffuser": ("beta", "lambda_", "attribution", "tv_mode", "tv_knots", "grad_at", "pick"),
          "rgg": ("lambda_", "attribution", "tv_mode", "tv_knots", "pick"), "rgg+": ()}


def previous_defaults(env: str, method: str) -> dict:
    """The default configuration before the official code's was made the default: RGG+ picked
    without lambda TV, "deeplift" was the rescale rule, and saliency rows took the exact TV gradient
    (by a one-sided difference on the latency-bound datasets)."""
    from rgg_ros.domains.locomotion import LATENCY_BOUND

    cfg = domain_for(env).planner_defaults(method).to_dict()
    g = cfg["guidance"]
    g.pop("pick", None)                 # results of then record no pick: theirs was gap_and_value
    if g["attribution"] == "deeplift_captum":
        g["attribution"] = "deeplift"
    elif g["attribution"] == "saliency":
        g["tv_mode"] = "forward_difference" if env in LATENCY_BOUND else "exact"
    return cfg


def preference(path: Path, r: dict, shipped: str | None) -> tuple:
    """The explicit order among runs of the same configuration: the shipped model's first, then a
    run on this project's reference machine (a name without a ``-host-`` suffix), then the
    shortest file name (the plainest), then the name itself."""
    return (r.get("bundle") != shipped if shipped else False, "-host-" in path.stem, len(path.name), path.name)


def default_result(results: Path, env: str, method: str, seed: int = 0, previous: bool = False,
                   inference: str = "eager") -> dict | None:
    """The result of ``method`` on ``env`` from episode seed ``seed`` drawn with the method's
    default configuration (``previous``: the defaults before the official code's) and the networks
    run as ``inference`` says, chosen among several by ``preference``."""
    want = previous_defaults(env, method) if previous else domain_for(env).planner_defaults(method).to_dict()
    shipped = bundle_hash(env) if env in shipped_bundles() else None
    runs = [(p, json.loads(p.read_text())) for p in results.glob(f"{env}-*.json")]
    runs.sort(key=lambda pr: preference(pr[0], pr[1], shipped))
    for path, r in runs:
        if r.get("env") != env or r.get("planner") != method or "score" not in r:
            continue
        if r.get("seed", 0) != seed:
            continue
        if r.get("inference", "eager") != inference:   # like with like across the table
            continue
        # a selection setting added after a run was recorded ran at its default
        selection = {**asdict(SelectionConfig()), **(r.get("selection") or {})}
        got = {"sampler": r.get("sampler"), "guidance": dict(r.get("guidance") or {}), "selection": selection}
        if previous:
            got["guidance"].pop("pick", None)
        wanted = {**want, "guidance": dict(want["guidance"])}
        for key in UNUSED[method]:          # settings the method does not read
            got["guidance"].pop(key, None), wanted["guidance"].pop(key, None)
        if all(got[k] == wanted[k] for k in got):
            return r
    return None


def behaviour_score(env: str, data: Path) -> str:
    """The data's mean episode score per part (medium-expert: medium / best), where its sidecar
    is here; for medium also the policy's mean action on its assessment seeds."""
    robot, _, kind = env.partition("-")
    out = []
    sidecar = data / f"{env}.json"
    if sidecar.exists():
        parts = json.loads(sidecar.read_text())["params"].get("collection", {})
        scores = [v["normalized_score_mean"] for v in parts.values() if "normalized_score_mean" in v]
        if scores:
            out.append(" / ".join(f"{v:.1f}" for v in scores) + " data")
    results = POLICIES_DIR / f"{robot}-medium" / "results.json"
    if kind == "medium" and results.exists():
        out.append(f"{json.loads(results.read_text())['assessment']['normalized_score_mean']:.1f} policy mean action")
    return ", ".join(out) or "-"


def cell(r: dict | None, shipped: str | None) -> str:
    if r is None:
        return "-"
    s = r["score"]
    falls, error = r.get("fall_rate"), (r.get("dynamic_error") or {}).get("mean")
    other = shipped is not None and r.get("bundle") != shipped
    # the artifacts beside the score: how often the episode ended in a fall, and the mean error
    # between a plan's next state and the simulator's under its first action
    artifacts = []
    if falls is not None:
        artifacts.append(f"{100 * falls:.0f}% falls")
    if error is not None:
        artifacts.append(f"error {error:.2f}")
    return (f"{s['mean']:.1f} +- {s['se']:.1f}" + (f" ({', '.join(artifacts)})" if artifacts else "")
            + (" (another model)" if other else ""))


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--results", default="results/locomotion")
    p.add_argument("--data", default="data")
    p.add_argument("--seed", type=int, default=0, help="first episode seed (0: the protocol's 0-14; 100: held out)")
    p.add_argument("--previous-defaults", action="store_true",
                   help="the runs of the defaults before the official code's (RGG+'s pick without lambda TV, "
                        "DeepLIFT's rescale rule, the saliency TV's exact gradient)")
    p.add_argument("--inference", choices=("eager", "fast"), default="eager",
                   help="how the runs' networks ran (eager: the seeds 0-14 table; fast: the default, "
                        "which the held-out runs of scripts/locomotion_heldout.sh use)")
    args = p.parse_args()
    results, data = Path(args.results), Path(args.data)
    print("| dataset | behaviour | paper Diffuser / RGG / RGG+ | Diffuser | RGG | RGG+ |")
    print("| --- | --- | --- | --- | --- | --- |")
    for robot in ROBOTS:
        for kind in KINDS:
            env = f"{robot}-{kind}"
            shipped = bundle_hash(env) if env in shipped_bundles() else None
            ours = [cell(default_result(results, env, m, args.seed, args.previous_defaults, args.inference), shipped) for m in METHODS]
            paper = " / ".join(f"{v:.1f}" for v in PAPER[env])
            print(f"| {env} | {behaviour_score(env, data)} | {paper} | " + " | ".join(ours) + " |")
    print(f"\n(15 episodes, seeds {args.seed}-{args.seed + 14}, mean +- SE, "
          f"{'the previous defaults' if args.previous_defaults else 'the default configuration'}, "
          f"the networks run {'eagerly' if args.inference == 'eager' else 'traced (fast inference)'}; falls: episodes ended early; error: "
          "mean dynamic error of the plans; '-': not trained or not evaluated here; 'another model': not the "
          "shipped bundle of the dataset)")


if __name__ == "__main__":
    main()
