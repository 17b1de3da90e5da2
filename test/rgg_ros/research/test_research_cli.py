"""`rgg research`: its own group, never imported by the product commands; the study-only flags live there."""
import subprocess
import sys

import pytest

from rgg_ros.cli.main import build_parser
from rgg_ros.research.cli import STUDIES
from rgg_ros.research.cli import build_parser as research_parser


def test_the_product_parser_never_imports_the_research_package():
    code = ("import sys; from rgg_ros.cli.main import build_parser; build_parser(); "
            "print(any(m.startswith('rgg_ros.research') for m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "False"


def test_every_study_parses_and_the_study_flags_left_the_product_command():
    assert set(STUDIES) >= {"selection", "attribution", "sweep", "gap-options", "gap-threshold", "gap-readings",
                            "train-gap-predictor", "train-discriminator"}
    args = research_parser().parse_args(["train-gap-predictor", "--bundle", "b", "--labels", "l", "--target",
                                         "crossing", "--low-t-fraction", "0.5", "--train-backbone"])
    assert args.target == "crossing" and args.low_t_fraction == 0.5 and args.train_backbone
    product = build_parser()
    assert product.parse_args(["train", "gap-predictor", "--bundle", "b", "--labels", "l"]).target == "gap"
    for flag in (["--target", "crossing"], ["--low-t-fraction", "0.5"], ["--train-backbone"]):
        with pytest.raises(SystemExit):
            product.parse_args(["train", "gap-predictor", "--bundle", "b", "--labels", "l", *flag])
    for gone in (["train", "discriminator", "--bundle", "b", "--labels", "l"], ["gaps", "select", "--out", "x"],
                 ["selection", "--out", "x"]):
        with pytest.raises(SystemExit):
            product.parse_args(gone)


def test_research_errors_are_one_line_with_the_study_name(capsys):
    from rgg_ros.cli.main import main

    assert main(["research", "gap-readings", "missing-plans.npz", "--bundle", "no-such-bundle"]) == 2
    assert capsys.readouterr().err.startswith("rgg research gap-readings: error:")
