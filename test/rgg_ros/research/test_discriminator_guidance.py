import numpy as np
import torch

from rgg_ros.research.discriminator_guidance import DiscriminatorGuide, train_discriminator
from rgg_ros.guidance.gap_predictor import GapPredictor
from rgg_ros.guidance.labelling import LabelConfig, label_plans
from rgg_ros.guidance.restoration_gap import GapConfig
from rgg_ros.planner import Planner
from rgg_ros.planner_factory import load_planner
from rgg_ros.planner_config import PlannerConfig, SamplerConfig
from rgg_ros.research.discriminator_method import DiscriminatorSelection
from rgg_ros.training.trainer import TrainConfig
from sim_bridge.data.collect import collect_maze2d
from sim_bridge.data.dataset_io import save_dataset


def test_discriminator_trains_and_dg_picks_the_most_real_candidate(tiny_bundle, tmp_path):
    planner = load_planner(tiny_bundle, SamplerConfig("ddim", 2))
    arrays, _, params = collect_maze2d("maze2d-umaze", 2000, seed=0, progress=False)
    data = save_dataset(tmp_path, "maze2d-umaze", arrays, params)
    label_plans(planner, arrays, "hash", tmp_path / "labels", LabelConfig(plans=16, chunk_size=16, batch_size=16),
                GapConfig(n_samples=2, n_steps=2), progress=False)
    cfg = TrainConfig(steps=300, batch_size=16, learning_rate=3e-3, checkpoint_every=300, ema_start=1000)
    result, bundle = train_discriminator(planner, tmp_path / "labels", data, cfg, tmp_path / "run",
                                         tmp_path / "tiny-dg", progress=False)
    assert bundle is not None and result.losses[-1] < result.losses[0]  # BCE falls below chance
    from rgg_ros.guidance.gap_bundle import DISCRIMINATOR_KIND, load_gap_predictor
    disc, _ = load_gap_predictor(bundle, planner, kind=DISCRIMINATOR_KIND)
    dg = Planner(planner.config, planner.diffusion, planner.normalizer, planner.domain,
                 PlannerConfig(method="dg", sampler=planner.sampler),
                 DiscriminatorSelection(disc, DiscriminatorGuide(disc, alpha=0.05)), planner.bundle_id)
    plan = dg.plan([-1.0, -1.0, 0.0, 0.0], [1.0, 1.0], seed=0, n_samples=4, keep_candidates=True)
    x = torch.from_numpy(dg.normalizer.normalize(plan.candidates.astype(np.float32)))
    logits = disc(x, torch.zeros(4, dtype=torch.long)).detach().numpy()
    np.testing.assert_allclose(plan.states, plan.candidates[int(np.argmax(logits))])


def test_dg_guide_ascends_the_logit():
    torch.manual_seed(0)
    from rgg_ros.diffusion.unet import TemporalUNet, UNetConfig
    disc = GapPredictor(TemporalUNet(4, 8, UNetConfig(dim=8, dim_mults=(1, 2))))
    guide = DiscriminatorGuide(disc, alpha=1.0)
    x = torch.randn(3, 8, 4)
    t = torch.zeros(3, dtype=torch.long)
    logit, grad = guide.gradients(x, {}, t)
    stepped = disc(x + 1e-2 * grad, t)
    assert torch.all(stepped > logit)
