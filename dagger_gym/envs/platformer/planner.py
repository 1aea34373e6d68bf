"""The platformer's expert: beam search over button combinations in the simulator itself.

The reference's Super Mario expert is "a near-optimal planning algorithm that has full access
to the game's internal state and can simulate exactly the consequence of future actions"
(Ross, Gordon & Bagnell, AISTATS 2011, §5.2), as the Mario AI competition's A* agents were.
This planner replans at every decision from the exact state: it expands every one of
:data:`ACTIONS` from each state of its beam, merges children that reach the same state (the
physics are exact, so equal tuples are equal futures), and keeps the ``beam_width`` best by
:func:`score` for ``depth`` decisions. The first action of the best leaf is the label. Its
labels are a pure function of the state (no plan is carried between calls), so a cloned env
gets the same labels, and a bounded memo of recent states skips repeated searches.

Transitions are cached too (``transition_cache`` entries of ``(state, buttons) -> child``,
emptied when full): consecutive searches start one decision apart and re-expand most of the
same states, so about 60% of :func:`~dagger_gym.envs.platformer.physics.advance` calls are
hits, and a label costs about half as much (1.8x on recorded runs; with the physics' one-loop
tick, 3.1x where the planner drives and 1.5x at a random policy's states,
``benchmarks/platformer_speed.py``). The physics are a pure function of the state and the
buttons on a fixed stage, so the labels are the same bits.

Slack. A planner that only maximises progress acts at the last possible moment: it jumps
from the last decision before a gap's edge and over an enemy just before contact, because
every earlier decision ties and :data:`ACTIONS` prefers not to jump. Such labels are right but
brittle for a learner that sees the world one tile at a time (the player runs about two tiles
per decision): one decision late is death. With ``slack=k`` (default 1) the planner keeps its
best first action only if holding it for ``k`` more decisions still leaves a surviving plan;
otherwise it takes the first action in :data:`ACTIONS` order that has that margin (or, if none
has, the best one). It then jumps one decision before the last moment, so a learner off by
one decision still survives, the property a human expert's labels have. Measured with one
linear SVM per button on 15 stages per round, walkers on half the runs (diagnostics, not
kept): DAgger after 5 rounds 2,357 units with slack 1 against 1,434 with slack 0.
"""

from __future__ import annotations

from collections import OrderedDict

from dagger_gym.envs.platformer.physics import (
    DEAD,
    DONE,
    FINISHED,
    JUMP,
    LEFT,
    ON_GROUND,
    RIGHT,
    SPEED,
    State,
    advance,
)
from dagger_gym.envs.platformer.stage import GROUND_ROWS, TILE, Stage

__all__ = ["ACTIONS", "BeamPlanner", "score"]

ACTIONS = (
    RIGHT | SPEED,
    RIGHT | SPEED | JUMP,
    RIGHT,
    RIGHT | JUMP,
    0,
    JUMP,
    LEFT,
    LEFT | JUMP,
)
"""The button combinations searched, in order of preference when scores tie."""

_DEAD_SCORE = -(10**12)
_FINISHED_SCORE = 10**12


def score(state: State, stage: Stage) -> int:
    """How good a leaf is: progress, with dying worst and finishing (sooner) best.

    In the air over a pit and already below the ground's surface, the player cannot come back
    up: such a leaf scores as dead, so the search sees a fall before it ends.
    """
    x, y, _, _, tick, _, flags = state
    if flags & DEAD:
        return _DEAD_SCORE + tick
    if flags & FINISHED:
        return _FINISHED_SCORE - tick
    if not flags & ON_GROUND and y < GROUND_ROWS * TILE:
        return _DEAD_SCORE + tick
    return x


class BeamPlanner:
    """Beam search over :data:`ACTIONS` from the exact simulator state.

    Args:
        stage: The stage to plan on.
        depth: Decisions looked ahead (5 = 1 s).
        beam_width: States kept per depth.
        memo_size: Recent (state, label) pairs remembered.
        transition_cache: Simulated transitions remembered (0: none); about 200 bytes each.
        slack: Decisions the chosen action must be holdable for and still survive (0: the
            plain beam search's choice).
    """

    def __init__(
        self,
        stage: Stage,
        depth: int = 5,
        beam_width: int = 3,
        memo_size: int = 512,
        slack: int = 1,
        transition_cache: int = 100_000,
    ) -> None:
        """Plan on ``stage``; see the class docstring."""
        if slack < 0:
            raise ValueError(f"slack must be an integer >= 0, got {slack!r}.")
        if transition_cache < 0:
            raise ValueError(
                f"transition_cache must be an integer >= 0 (0: no cache), got {transition_cache!r}."
            )
        self.stage = stage
        self.depth = depth
        self.beam_width = beam_width
        self.slack = slack
        self.memo_size = memo_size
        self._memo: OrderedDict[State, int] = OrderedDict()
        self.nodes_expanded = 0
        self.transition_cache = transition_cache
        self._transitions: dict[tuple[State, int], State] = {}

    def _advance(self, state: State, buttons: int) -> State:
        """:func:`advance` on this planner's stage, through the transition cache."""
        key = (state, buttons)
        child = self._transitions.get(key)
        if child is None:
            child = advance(state, buttons, self.stage)
            if self.transition_cache:
                if len(self._transitions) >= self.transition_cache:
                    self._transitions.clear()
                self._transitions[key] = child
        return child

    def act(self, state: State) -> int:
        """The expert's buttons (an int of LEFT/RIGHT/JUMP/SPEED bits) at ``state``."""
        memo = self._memo
        if state in memo:
            memo.move_to_end(state)
            return memo[state]
        buttons = self._search(state)
        memo[state] = buttons
        if len(memo) > self.memo_size:
            memo.popitem(last=False)
        return buttons

    def _search(self, state: State) -> int:
        best, _ = self._beam(state, self.depth)
        if self.slack == 0 or self._holds(state, best):
            return best
        for buttons in ACTIONS:
            if buttons != best and self._holds(state, buttons):
                return buttons
        return best

    def _holds(self, state: State, buttons: int) -> bool:
        """Whether ``buttons`` held for ``1 + slack`` decisions still leaves a surviving plan."""
        for _ in range(self.slack + 1):
            state = self._advance(state, buttons)
        if state[6] & DONE:
            return not state[6] & DEAD
        return self._beam(state, self.depth - 1)[1] > _DEAD_SCORE // 2

    def _beam(self, state: State, depth: int) -> tuple[int, int]:
        """The beam search's best first action from ``state`` and its leaf's score."""
        stage = self.stage
        beam: list[tuple[State, int]] = [(state, -1)]
        best_first, best_score = ACTIONS[0], score(state, stage)
        for level in range(depth):
            children: dict[State, int] = {}
            for parent, first in beam:
                for buttons in ACTIONS:
                    child = self._advance(parent, buttons)
                    if child not in children:
                        children[child] = buttons if first < 0 else first
            self.nodes_expanded += len(beam) * len(ACTIONS)
            scored = sorted(
                ((score(child, stage), child, first) for child, first in children.items()),
                key=lambda item: -item[0],
            )
            top_score = scored[0][0]
            if top_score > _DEAD_SCORE // 2 or level == 0:
                # The deepest surviving leaf decides; a level where all die keeps the last one.
                best_first, best_score = scored[0][2], top_score
            if top_score >= _FINISHED_SCORE // 2:
                break
            beam = [(c, f) for s, c, f in scored[: self.beam_width] if s > _DEAD_SCORE // 2]
            if not beam:
                break
        return best_first, best_score
