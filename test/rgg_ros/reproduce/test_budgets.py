"""The budget presets: typed, ordered by cost, and the cpu preset equal to what the shipped
hopper-medium bundles record of their own training."""
import json
from dataclasses import fields

import pytest

from rgg_ros.bundle import SHIPPED_DIR
from rgg_ros.reproduce.budgets import CPU, PRESETS, REFERENCE, SMOKE, budget_named


def shipped(name: str) -> dict:
    return json.loads((SHIPPED_DIR / name / "config.json").read_text())


def test_the_cpu_preset_is_what_the_shipped_hopper_medium_bundles_were_trained_with():
    diffuser, value, gap = shipped("hopper-medium"), shipped("hopper-medium-value"), shipped("hopper-medium-gap")
    assert CPU.diffuser.steps == diffuser["training"]["steps"]
    assert CPU.diffuser.dim == diffuser["model"]["unet"]["dim"]
    assert CPU.diffuser.batch_size == diffuser["training"]["train_config"]["batch_size"]
    assert CPU.value.steps == value["training"]["steps"]
    assert CPU.value.batch_size == value["training"]["train_config"]["batch_size"]
    labels = gap["training"]["labels_manifest"]["label_config"]
    assert (CPU.labels.plans, CPU.labels.chunk_size, CPU.labels.batch_size) == (
        labels["plans"], labels["chunk_size"], labels["batch_size"])
    assert CPU.gap.steps == gap["training"]["steps"]
    assert CPU.eval.episodes == 15 and CPU.eval.seeds == (100, 114) and CPU.eval.tuning_seeds == (0, 14)


def test_the_cpu_labels_use_the_gap_reading_the_shipped_predictor_was_labelled_with():
    from rgg_ros.domains import domain_for

    recorded = shipped("hopper-medium-gap")["training"]["labels_manifest"]["gap_config"]
    reading = domain_for("hopper-medium").gap_config(CPU.labels.gap_reading).to_dict()
    assert {k: reading[k] for k in ("n_samples", "sampler", "n_steps", "reduction", "dims")} == \
        {k: recorded[k] for k in ("n_samples", "sampler", "n_steps", "reduction", "dims")}


def test_the_reference_preset_is_the_papers_settings():
    from rgg_ros.domains import domain_for

    defaults = domain_for("hopper-medium").training_defaults()
    assert REFERENCE.diffuser.dim == 32 and REFERENCE.diffuser.steps == 1_000_000
    assert (REFERENCE.diffuser.horizon or defaults["horizon"]) == 32
    assert (REFERENCE.diffuser.n_timesteps or defaults["n_timesteps"]) == 20
    assert REFERENCE.eval.n_samples == 64 and REFERENCE.eval.sampler == "ddpm" and REFERENCE.eval.reference_guidance


def test_smoke_is_smaller_than_cpu_in_every_count_it_sets():
    for part in ("data", "diffuser", "value", "labels", "gap", "eval"):
        small, big = getattr(SMOKE, part), getattr(CPU, part)
        for f in fields(small):
            a, b = getattr(small, f.name), getattr(big, f.name)
            if f.name in ("steps", "plans", "episodes", "dim"):
                assert a < b, (part, f.name)


def test_presets_by_name_and_an_unknown_one_named():
    assert set(PRESETS) == {"smoke", "cpu", "reference"} and budget_named("cpu") is CPU
    with pytest.raises(ValueError, match="no budget preset 'gpu'.*smoke, cpu, reference"):
        budget_named("gpu")
