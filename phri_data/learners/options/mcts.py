"""Monte-Carlo tree search over option sequences with UCB1, and advice that adds children.

The tree's nodes are option sequences from the episode start (a node's state is what its
options did); node i keeps N_i, its visits, and V_i, the sum of the returns of the iterations
through it. One iteration (`TreeWalk`) is one episode, real or simulated on an `OptionModel`:

1. Selection: at a node whose available options all have children, the child maximising
   UCB1 (Auer, Cesa-Bianchi & Fischer 2002; in tree search UCT, Kocsis & Szepesvári 2006,
   "Bandit based Monte-Carlo planning"),
       Q̄_i + c √(ln N / N_i),    Q̄_i = normalise(V_i / N_i),
   N the parent's visits, c = ``exploration`` = √2 (UCB1's constant for rewards in [0, 1]).
   Returns are normalised to [0, 1] by the lowest and highest return backed up so far (the
   min–max normalisation of MuZero, Schrittwieser et al. 2020, Appendix B; 0.5 while they are
   equal), so c keeps its meaning whatever the task's reward scale. Ties: the first child in
   the node's ``available`` order.
2. Expansion: at a node with untried options, one of them, uniformly, becomes a child; the
   walk then leaves the tree.
3. Rollout: outside the tree, options uniformly at random (the default policy).
4. Backup: every node of the walk in the tree, the root included, gets N += 1, V += return.

Advice. When the person advises an option and the learner takes it (with probability
``feedback_probability``, drawn by the learner, `phri_data.learners.options.learner`), the walk
takes that option instead of 1–3: inside the tree it becomes a child of the current node if it
is not one yet ("added as a child node") and the walk stays in the tree, so an advised episode
adds its advised options to the tree in one go; outside the tree it replaces the rollout's
choice. Each choice draws exactly one uniform number from the generator, advised or not.

`search` runs iterations on a model (the benchmark's and the tests' planner); `greedy` reads
the learnt sequence off the tree (the child with the highest mean return, ties: most visits,
then ``available`` order).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, Final, Generic

import numpy as np

from phri_data.errors import LearnerError
from phri_data.planning.options import OptionModel, State

DEFAULT_EXPLORATION: Final = math.sqrt(2.0)
"""UCB1's c (Auer et al. 2002) for rewards in [0, 1]: the normalised returns."""


@dataclass
class Node:
    """An option sequence: ``visits`` N, ``value_sum`` V (sum of returns), children by option."""

    option: str | None = None
    visits: int = 0
    value_sum: float = 0.0
    children: dict[str, Node] = field(default_factory=dict)

    @property
    def mean(self) -> float:
        """V / N (0 before the first visit)."""
        return self.value_sum / self.visits if self.visits else 0.0


class OptionTree:
    """The search tree and its return range (module docstring)."""

    def __init__(self, exploration: float = DEFAULT_EXPLORATION) -> None:
        if not (math.isfinite(exploration) and exploration >= 0.0):
            raise LearnerError(f"mcts: exploration must be a number >= 0, got {exploration!r}")
        self.exploration = float(exploration)
        self.root = Node()
        self.low = math.inf
        self.high = -math.inf
        self.iterations = 0

    def normalised(self, value: float) -> float:
        """A return mapped to [0, 1] by the range backed up so far (0.5 while it is empty)."""
        if not self.high > self.low:
            return 0.5
        return (value - self.low) / (self.high - self.low)

    def ucb(self, parent: Node, child: Node) -> float:
        """Q̄_i + c √(ln N / N_i) of a visited child (inf for an unvisited one)."""
        if child.visits == 0:
            return math.inf
        bonus = math.sqrt(math.log(max(parent.visits, 1)) / child.visits)
        return self.normalised(child.mean) + self.exploration * bonus

    def walk(self) -> TreeWalk:
        """A new iteration from the root."""
        return TreeWalk(self)

    def size(self) -> int:
        """Nodes in the tree, the root included."""
        count, stack = 0, [self.root]
        while stack:
            node = stack.pop()
            count += 1
            stack.extend(node.children.values())
        return count

    def greedy(self, available: Callable[[tuple[str, ...]], tuple[str, ...]]) -> tuple[str, ...]:
        """The learnt sequence: from the root, the visited child with the highest mean return
        (ties: most visits, then `available` order) while there is one; ``available(prefix)``
        gives the options after a prefix."""
        out: tuple[str, ...] = ()
        node = self.root
        while True:
            order = available(out)
            visited = [(o, node.children[o]) for o in order if o in node.children]
            visited = [(o, c) for o, c in visited if c.visits > 0]
            if not visited:
                return out
            rank = [(c.mean, c.visits, -i) for i, (_, c) in enumerate(visited)]
            option, node = visited[max(range(len(visited)), key=rank.__getitem__)]
            out = (*out, option)

    def state_dict(self) -> dict[str, Any]:
        """Size, iterations and return range (JSON-able: None for an empty range)."""
        return {
            "nodes": self.size(),
            "iterations": self.iterations,
            "root_visits": self.root.visits,
            "return_low": self.low if math.isfinite(self.low) else None,
            "return_high": self.high if math.isfinite(self.high) else None,
            "exploration": self.exploration,
        }


class TreeWalk:
    """One iteration: `choose` at every decision, `backup` with the episode's return."""

    def __init__(self, tree: OptionTree) -> None:
        self.tree = tree
        self.path: list[Node] = [tree.root]
        self.in_tree = True
        self.done = False

    def choose(
        self, available: tuple[str, ...], rng: np.random.Generator, advice: str | None = None
    ) -> tuple[str, str]:
        """The option to take among `available` (non-empty) and how it was chosen: "advice",
        "ucb", "expand" or "rollout". One uniform draw from `rng`, always."""
        if self.done:
            raise LearnerError("mcts: the walk was already backed up")
        if not available:
            raise LearnerError("mcts: no option is available at this decision")
        u = float(rng.random())
        if advice is not None and advice not in available:
            raise LearnerError(f"mcts: advised option {advice!r} is not in {available}")
        if not self.in_tree:
            if advice is not None:
                return advice, "advice"
            return available[min(int(u * len(available)), len(available) - 1)], "rollout"
        node = self.path[-1]
        if advice is not None:
            self.path.append(node.children.setdefault(advice, Node(advice)))
            return advice, "advice"
        untried = [o for o in available if o not in node.children]
        if untried:
            option = untried[min(int(u * len(untried)), len(untried) - 1)]
            self.path.append(node.children.setdefault(option, Node(option)))
            self.in_tree = False
            return option, "expand"
        scores = [self.tree.ucb(node, node.children[o]) for o in available]
        option = available[max(range(len(scores)), key=scores.__getitem__)]  # first of ties
        self.path.append(node.children[option])
        return option, "ucb"

    def backup(self, value: float) -> None:
        """Add the iteration's return to every node of the walk in the tree."""
        if self.done:
            raise LearnerError("mcts: the walk was already backed up")
        if not math.isfinite(value):
            raise LearnerError(f"mcts: the return must be finite, got {value!r}")
        for node in self.path:
            node.visits += 1
            node.value_sum += value
        self.tree.low = min(self.tree.low, value)
        self.tree.high = max(self.tree.high, value)
        self.tree.iterations += 1
        self.done = True


@dataclass
class SearchResult(Generic[State]):
    """What `search` found: the tree, the returns of its iterations, and the greedy
    sequence."""

    tree: OptionTree
    returns: list[float]
    sequence: tuple[str, ...]


def search(
    model: OptionModel[State],
    iterations: int,
    rng: np.random.Generator,
    exploration: float = DEFAULT_EXPLORATION,
    tree: OptionTree | None = None,
) -> SearchResult[State]:
    """`iterations` MCTS iterations on `model` from its initial state (into `tree`, or a new
    one), each a full episode: selection, expansion, random rollout, backup."""
    if isinstance(iterations, bool) or not isinstance(iterations, int) or iterations < 0:
        raise LearnerError(f"mcts: iterations must be an integer >= 0, got {iterations!r}")
    tree = OptionTree(exploration) if tree is None else tree
    returns = []
    for _ in range(iterations):
        walk, state, total = tree.walk(), model.initial(), 0.0
        options = model.available(state)
        while options:
            option, _ = walk.choose(options, rng)
            state, reward = model.step(state, option)
            total += reward
            options = model.available(state)
        walk.backup(total)
        returns.append(total)
    return SearchResult(tree, returns, tree.greedy(lambda prefix: _available(model, prefix)))


def _available(model: OptionModel[State], prefix: tuple[str, ...]) -> tuple[str, ...]:
    state = model.initial()
    for option in prefix:
        state, _ = model.step(state, option)
    return model.available(state)
