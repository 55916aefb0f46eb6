"""MCTS over option sequences (`phri_data.learners.options.mcts`): UCB1, advice, and that the
search finds the optimal sequence of tasks whose optimum is known."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest

from phri_data.errors import LearnerError
from phri_data.learners.options.mcts import Node, OptionTree, search
from phri_data.planning.options import OptionPlanner, TabletopModel, best_sequence
from phri_data.robot.kinematics import ArmKinematics
from phri_data.tasks.tabletop import TABLETOP

SITES = {"A": (1.0, 0.0), "B": (2.0, 1.0), "C": (0.0, 2.0)}
DOCK = (3.0, 0.0)

Tour = tuple[tuple[float, float], tuple[str, ...]]


class ThreeSites:
    """Visit A, B and C once each from (0, 0), in any order, then ``home`` to the dock at
    (3, 0); reward −distance. The orders' returns (−6.886 for A C B, the next −7.064) are
    computed independently in `test_the_small_task_has_the_optimum_we_think`."""

    def initial(self) -> Tour:
        return (0.0, 0.0), ()

    def available(self, state: Tour) -> tuple[str, ...]:
        _, seen = state
        if "home" in seen:
            return ()
        left = tuple(f"go:{n}" for n in SITES if n not in seen)
        return left if left else ("home",)

    def step(self, state: Tour, option: str) -> tuple[Tour, float]:
        pos, seen = state
        to = DOCK if option == "home" else SITES[option[3:]]
        name = "home" if option == "home" else option[3:]
        return (to, (*seen, name)), -math.dist(pos, to)


def _tour_return(order: tuple[str, ...]) -> float:
    points = [(0.0, 0.0), *(SITES[n] for n in order), DOCK]
    return -sum(math.dist(a, b) for a, b in itertools.pairwise(points))


def test_the_small_task_has_the_optimum_we_think() -> None:
    returns = {order: _tour_return(order) for order in itertools.permutations("ABC")}
    ranked = sorted(returns, key=returns.__getitem__, reverse=True)
    assert ranked[0] == ("A", "C", "B")
    assert returns[ranked[0]] - returns[ranked[1]] > 0.15  # a unique optimum, with a margin
    sequence, value = best_sequence(ThreeSites())
    assert sequence == ("go:A", "go:C", "go:B", "home")
    assert value == pytest.approx(returns[ranked[0]], abs=1e-12)


@pytest.mark.parametrize("seed", range(10))
def test_mcts_finds_the_optimal_sequence_of_the_small_task(seed: int) -> None:
    """Six complete orders: every seed's greedy sequence is the optimum after 100 iterations
    (the slowest of 50 seeds needed 42) and stays it through 300."""
    model = ThreeSites()
    optimum = best_sequence(model)[0]
    rng = np.random.default_rng(seed)
    tree = OptionTree()
    assert search(model, 100, rng, tree=tree).sequence == optimum
    assert search(model, 200, rng, tree=tree).sequence == optimum
    assert tree.iterations == 300 and tree.root.visits == 300
    assert tree.size() == 1 + 3 + 6 + 6 + 6  # every node of the 6 orders, each expanded once


def test_mcts_finds_the_tabletop_optimum_on_the_task_model() -> None:
    """14 complete sequences; 400 iterations give the exhaustive search's optimum for every one
    of 5 seeds (the path ratios separate the two successful orders by 0.68 m)."""
    planner = OptionPlanner(TABLETOP, ArmKinematics())
    model = TabletopModel(planner, TABLETOP.theta_star)
    optimum, value = best_sequence(model)
    assert optimum == ("pick:mug", "place:mug", "pick:box", "place:box", "clear", "home")
    for seed in range(5):
        result = search(model, 400, np.random.default_rng(seed))
        assert result.sequence == optimum
        assert max(result.returns) == pytest.approx(value, abs=1e-12)


def test_ucb_is_the_normalised_mean_plus_the_exploration_bonus() -> None:
    tree = OptionTree(exploration=2.0)
    tree.low, tree.high = -10.0, -2.0
    parent = Node(visits=20)
    child = Node("a", visits=5, value_sum=-20.0)  # mean −4: normalised 0.75
    assert tree.ucb(parent, child) == pytest.approx(0.75 + 2.0 * math.sqrt(math.log(20) / 5))
    assert tree.ucb(parent, Node("b")) == math.inf
    assert OptionTree().normalised(3.0) == 0.5  # no range yet


def test_selection_expands_untried_options_before_using_ucb() -> None:
    tree, rng = OptionTree(), np.random.default_rng(0)
    hows = []
    for _ in range(3):
        walk = tree.walk()
        option, how = walk.choose(("a", "b", "c"), rng)
        hows.append(how)
        assert not walk.in_tree
        walk.backup({"a": 1.0, "b": 0.0, "c": 0.5}[option])
    assert hows == ["expand"] * 3 and set(tree.root.children) == {"a", "b", "c"}
    walk = tree.walk()
    option, how = walk.choose(("a", "b", "c"), rng)
    assert how == "ucb" and option == "a"  # equal bonuses: the best mean wins


def test_advice_is_taken_and_added_as_a_child_and_the_walk_stays_in_the_tree() -> None:
    tree, rng = OptionTree(), np.random.default_rng(0)
    walk = tree.walk()
    assert walk.choose(("a", "b"), rng, advice="b") == ("b", "advice")
    assert walk.in_tree and set(tree.root.children) == {"b"}
    assert walk.choose(("c", "d"), rng, advice="d") == ("d", "advice")
    _, how = walk.choose(("e", "f"), rng)
    assert how == "expand" and not walk.in_tree
    assert walk.choose(("g", "h"), rng, advice="h") == ("h", "advice")  # outside: no node
    walk.backup(-1.0)
    assert tree.size() == 4 and tree.root.children["b"].children["d"].visits == 1
    with pytest.raises(LearnerError, match="already backed up"):
        walk.backup(0.0)
    with pytest.raises(LearnerError, match=r"advised option 'z' is not in \('a', 'b'\)"):
        tree.walk().choose(("a", "b"), rng, advice="z")


def test_every_choice_draws_one_number_so_searches_repeat() -> None:
    model = ThreeSites()
    assert search(model, 50, np.random.default_rng(3)).returns == (
        search(model, 50, np.random.default_rng(3)).returns
    )
    after = []
    for advice in (None, "b"):
        rng = np.random.default_rng(3)
        OptionTree().walk().choose(("a", "b"), rng, advice)
        after.append(rng.random())
    rng = np.random.default_rng(3)
    rng.random()
    assert after == [rng.random()] * 2  # advised or not, one draw


def test_bad_settings_name_the_value() -> None:
    with pytest.raises(LearnerError, match="exploration must be a number >= 0, got -1"):
        OptionTree(exploration=-1.0)
    with pytest.raises(LearnerError, match=r"iterations must be an integer >= 0, got 2\.5"):
        search(ThreeSites(), 2.5, np.random.default_rng(0))  # type: ignore[arg-type]
    with pytest.raises(LearnerError, match="return must be finite, got nan"):
        OptionTree().walk().backup(math.nan)
