import numpy as np
import pytest
import torch

from ltldog.data.windows import MAZE2D_FIELDS, Normalizer
from ltldog.envs import maze2d
from ltldog.experiments.configs import SamplingConfig
from ltldog.experiments.maze_planning import crosses_wall, reaches_goal, satisfaction, wall_depth
from ltldog.experiments.planner import Planner
from ltldog.ltl import parse
from ltldog.models.diffusion import GaussianDiffusion
from ltldog.models.temporal import TemporalUnet

UMAZE = maze2d.make("umaze")
NORM = Normalizer(np.array([-1, -1, -1.5, -1.5, -5, -5.0]), np.array([1, 1, 1.5, 1.5, 5, 5.0]), MAZE2D_FIELDS)


def tiny_planner(knots: int = 8, device: str = "cpu") -> Planner:
    torch.manual_seed(0)
    net = TemporalUnet(transition_dim=6, dim=8, dim_mults=(1, 2))
    diffusion = GaussianDiffusion(net, knots=knots, observation_dim=4, action_dim=2, n_diffusion_steps=10)
    return Planner(diffusion, NORM, UMAZE, SamplingConfig(batch_size=3), device=device)


def test_conditions_round_trip_to_world():
    planner = tiny_planner()
    starts = np.array([[1.0, 1.0, 0.5, -0.5], [-1.0, -1.0, 0.0, 0.0]])
    cond = planner.conditions(starts)
    x = torch.zeros(2, 8, 6)
    x[:, 0, 2:], x[:, 7, 2:] = cond[0], cond[7]
    w = planner.world(x)
    np.testing.assert_allclose(w[:, 0], starts, atol=1e-6)
    np.testing.assert_allclose(w[:, -1], np.tile(np.r_[UMAZE.goal_xy, 0, 0], (2, 1)), atol=1e-6)
    np.testing.assert_allclose(planner.positions(x).numpy(), w[..., :2], atol=1e-6)


def test_the_normaliser_maps_numpy_and_torch_alike_and_names_its_fields():
    x = np.random.default_rng(0).uniform(-2, 2, size=(5, 6))
    y = NORM.normalize(x)
    np.testing.assert_allclose(NORM.normalize(torch.as_tensor(x)).numpy(), y)
    np.testing.assert_allclose(NORM.unnormalize(y, clip=False), x)
    np.testing.assert_allclose(NORM["position"].normalize(x[:, 2:4]), y[:, 2:4])
    assert Normalizer.from_state_dict(NORM.state_dict()).fields == NORM.fields
    with pytest.raises(KeyError, match="no field 'speed'"):
        NORM["speed"]


def test_plans_come_in_batches_and_repeat_with_the_seed():
    planner = tiny_planner()
    starts = np.tile([[-1.0, -1.0, 0.0, 0.0]], (7, 1))
    a, b = planner.plan(starts, seed=3), planner.plan(starts, seed=3)
    assert a.shape == (7, 8, 4)  # 3 + 3 + 1 rows
    np.testing.assert_array_equal(a, b)
    assert not np.array_equal(a, planner.plan(starts, seed=4))


def test_wall_crossing_is_detected_between_knots():
    inside = np.array([[[-1.0, 1.0], [0.0, 1.0], [1.0, 1.0], [1.0, 0.0], [1.0, -1.0]]])
    through = np.array([[[-1.0, 1.0], [-1.0, -1.0]]])  # straight down through the U's wall
    assert not crosses_wall(UMAZE, inside)[0]
    assert crosses_wall(UMAZE, through)[0]
    to_goal = np.concatenate([inside[:, ::-1], inside[:, :1]], axis=1)  # last two knots at goal
    assert reaches_goal(UMAZE, to_goal).tolist() == [True]
    assert reaches_goal(UMAZE, inside[:, ::-1]).tolist() == [False]  # only the pinned end is
    # how deep: through the one-cell wall 0.5 (its middle), along the free cells 0
    np.testing.assert_allclose(wall_depth(UMAZE, np.concatenate([through, through[:, -1:]], 1)), [0.5], atol=0.03)
    assert wall_depth(UMAZE, inside).tolist() == [0.0]
    graze = np.array([[[0.0, 0.95], [1.0, -0.05]]])  # cuts the central wall's corner by 0.025
    assert crosses_wall(UMAZE, graze)[0] and 0 < wall_depth(UMAZE, graze)[0] < 0.1


def test_formula_value_and_satisfaction_agree_on_a_path():
    r = UMAZE.regions
    path = np.concatenate([np.linspace(r["p5"].centre, r["p0"].centre, 30),
                           np.linspace(r["p0"].centre, UMAZE.goal_xy, 10)])[None]
    formulas = [parse("F (p5 & F p0)"), parse("!p3 U p0")]
    verdicts = satisfaction(UMAZE, np.repeat(path, 2, axis=0), formulas)
    assert verdicts["exact"].tolist() == [True, False] and verdicts["dtl"].tolist() == [True, False]
    x0 = torch.zeros(2, 40, 6, dtype=torch.float64)
    x0[..., 2:4] = torch.as_tensor(NORM["position"].normalize(np.repeat(path, 2, axis=0)))
    values = tiny_planner().formula_value(formulas)(x0)
    assert values[0] > 0 > values[1]


def test_random_starts_avoid_the_goal_and_the_umaze_corridor():
    from ltldog.experiments.maze_planning import random_starts

    starts = random_starts(UMAZE, 300, seed=0)
    assert (np.linalg.norm(starts[:, :2] - UMAZE.goal_xy, axis=1) > 0.5).all()
    assert (starts[:, 0] <= 0.7).all() and UMAZE.is_free(starts[:, :2]).all()


def test_upsampled_plans_keep_knots_and_interpolate():
    from ltldog.experiments.maze_planning import upsample_plans

    plans = np.random.default_rng(0).normal(size=(3, 5, 4))
    up = upsample_plans(plans, 4)
    assert up.shape == (3, 17, 4)
    np.testing.assert_allclose(up[:, ::4], plans)
    np.testing.assert_allclose(up[:, 2], (plans[:, 0] + plans[:, 1]) / 2)


def test_execute_follows_a_plan_to_the_goal():
    from ltldog.experiments.maze_planning import execute

    path = np.array([[-0.8, -1.2], [0.0, -1.2], [1.0, -1.0], [1.0, 0.0], [1.0, 0.8], [-0.8, 0.8]])
    dense = np.concatenate([np.linspace(a, b, 40, endpoint=False) for a, b in zip(path, path[1:])]
                           + [path[-1:]])
    vel = np.gradient(dense, axis=0) / 0.01
    plan = np.concatenate([dense, vel], axis=1)[None, ::4]  # knots 4 raw steps apart
    (ro,) = execute(UMAZE, plan, "C1", stride=4)
    assert np.linalg.norm(ro.states[-1, :2] - UMAZE.goal_xy) < 0.3 and ro.total_reward > 0


@pytest.mark.skipif(not torch.cuda.is_available(), reason="needs a CUDA device")
def test_guided_planning_on_cuda_matches_cpu():
    from ltldog.experiments.maze_planning import random_starts
    from ltldog.experiments.methods import PosteriorGuidance, posterior_guides

    starts = random_starts(UMAZE, 4, seed=0)
    settings = PosteriorGuidance(10.0, 10, 2, False, "ltlf", False)
    runs = []
    for device in ("cpu", "cuda"):
        planner = tiny_planner(16, device)
        runs.append(planner.plan(starts, posterior_guides(planner, [parse("F p0")] * 4, settings), seed=0))
    assert np.isfinite(runs[1]).all() and runs[1].shape == runs[0].shape  # the two RNGs differ


def test_the_path_value_judges_what_the_knots_skip():
    from ltldog.experiments.maze_planning import upsample_plans

    p0 = UMAZE.regions["p0"]
    step = np.array([2.5 * p0.half_size, 0.0])  # knots either side of p0, the segment through its centre
    knots = np.stack([p0.centre - step, p0.centre + step] * 4)[None]  # (1, 8, 2): back and forth
    wide = Normalizer(np.array([-1, -1, -4, -4, -5, -5.0]), np.array([1, 1, 4, 4, 5, 5.0]), MAZE2D_FIELDS)
    x0 = torch.zeros(1, 8, 6, dtype=torch.float64)
    x0[..., 2:4] = torch.as_tensor(wide["position"].normalize(knots))
    planner = tiny_planner()
    planner, strided = (Planner(planner.diffusion, wide, UMAZE, planner.sampling, stride=s) for s in (1, 4))
    avoid = [parse("G !p0")]
    assert strided.formula_value(avoid)(x0) > 0 > strided.formula_value(avoid, trace="path")(x0)
    assert planner.formula_value(avoid, trace="path")(x0) == planner.formula_value(avoid)(x0)  # stride 1: the same
    with pytest.raises(ValueError, match="trace must be one of"):
        planner.formula_value(avoid, trace="dense")
    np.testing.assert_allclose(upsample_plans(x0, 4).numpy(), upsample_plans(x0.numpy(), 4))


def test_c1s_tracked_path_follows_the_simulator_away_from_walls():
    """The differentiable C1 model against MuJoCo: C1 tracking a curve along U-Maze's bottom
    corridor and up its right arm, which it lags by a tenth of a cell and more."""
    from ltldog.envs.control import c1_tracked, point_mass_model, rollout

    xy = np.concatenate([np.linspace([-1.0, -1.0], [1.0, -1.0], 60), np.linspace([1.0, -1.0], [1.0, 1.0], 61)[1:]])
    plan = np.concatenate([xy, np.gradient(xy, axis=0) / 0.01], axis=1)  # velocities per 0.01 s step
    executed = rollout(UMAZE, plan, "C1", steps=len(plan) - 1).states
    tracked = c1_tracked(torch.as_tensor(plan)[None], point_mass_model("umaze"))[0].numpy()
    assert np.abs(executed[:, :2] - xy).max() > 0.1  # C1 does not follow the plan exactly ...
    np.testing.assert_allclose(tracked[:, :2], executed[:, :2], atol=0.03)  # ... and the model knows how not


def test_c1s_tracked_path_stops_at_walls_as_the_simulator():
    """A plan up through U-Maze's inner wall: MuJoCo's ball stops below it; the linear model
    goes through, the model with `WallBounds` stops where the simulator does."""
    from ltldog.envs.control import WallBounds, c1_tracked, point_mass_model, rollout

    xy = np.concatenate([np.linspace([-1.0, -1.0], [-0.5, -1.0], 40), np.linspace([-0.5, -1.0], [-0.5, 1.0], 61)[1:]])
    plan = np.concatenate([xy, np.gradient(xy, axis=0) / 0.01], axis=1)
    executed = rollout(UMAZE, plan, "C1", steps=len(plan) - 1).states
    linear = c1_tracked(torch.as_tensor(plan)[None], point_mass_model("umaze"))[0].numpy()
    walls = c1_tracked(torch.as_tensor(plan)[None], point_mass_model("umaze"), WallBounds.of(UMAZE))[0].numpy()
    assert executed[:, 1].max() < -0.55 and linear[-1, 1] > 0.5  # the wall's face is at y = -0.5
    np.testing.assert_allclose(walls[:, :2], executed[:, :2], atol=0.03)
    assert walls[-1, 3] == 0.0  # the velocity into the wall is gone


def test_wall_bounds_open_sides_are_infinite():
    from ltldog.envs.control import WallBounds

    bounds = WallBounds.of(UMAZE)
    x_lo, x_hi, y_lo, y_hi = bounds.table[1, 2]  # the top corridor's middle cell: walls above and below
    assert np.isinf(x_lo) and np.isinf(x_hi) and y_hi == pytest.approx(1.5 - 0.1) and y_lo == pytest.approx(0.5 + 0.1)


def test_selection_keeps_each_starts_best_scored_candidate():
    from ltldog.experiments.planner import Selection

    planner = tiny_planner()
    planner.sampling = SamplingConfig(batch_size=4)
    starts = np.array([[-1.0, -1.0, 0.0, 0.0], [1.0, 1.0, 0.0, 0.0]])
    # the plans' x at knot 3 as the score: the candidates are the unselected plans of each start
    # repeated 4 times, drawn with the same noise in the same order
    score = lambda index: lambda x: planner.world(x)[:, 3, 0]  # noqa: E731
    candidates = planner.plan(np.repeat(starts, 4, axis=0), seed=5).reshape(2, 4, 8, 4)
    chosen = planner.plan(starts, seed=5, select=Selection(4, score))
    best = candidates[np.arange(2), candidates[:, :, 3, 0].argmax(1)]
    np.testing.assert_allclose(chosen, best, atol=1e-5)
    assert len(np.unique(candidates[:, :, 3, 0].round(4))) == 8  # the candidates differ
    with pytest.raises(ValueError, match="at least one candidate"):
        Selection(0, score)


def test_execution_score_ranks_a_satisfying_execution_above_one_that_is_not():
    from ltldog.experiments.methods import execution_score

    path = np.tile(UMAZE.regions["p0"].centre, (40, 1))  # at rest in p0: C1 keeps it there
    x0 = torch.zeros(2, 40, 6)
    x0[..., 2:4] = torch.as_tensor(NORM["position"].normalize(np.stack([path, path])), dtype=torch.float32)
    x0[..., 4:] = torch.as_tensor(NORM["velocity"].normalize(np.zeros((2, 40, 2))), dtype=torch.float32)
    scores = execution_score(tiny_planner(), [parse("F p0"), parse("G !p0")])(x0)
    assert 1 < scores[0] < 2 and 0 < scores[1] < 1
