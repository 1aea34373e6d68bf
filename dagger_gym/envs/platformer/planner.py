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
"""

from __future__ import annotations

from collections import OrderedDict

from dagger_gym.envs.platformer.physics import (
    DEAD,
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
    """

    def __init__(self, stage: Stage, depth: int = 5, beam_width: int = 3, memo_size: int = 512):
        """Plan on ``stage``; see the class docstring."""
        self.stage = stage
        self.depth = depth
        self.beam_width = beam_width
        self.memo_size = memo_size
        self._memo: OrderedDict[State, int] = OrderedDict()
        self.nodes_expanded = 0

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
        stage = self.stage
        beam: list[tuple[State, int]] = [(state, -1)]
        best_first = ACTIONS[0]
        for level in range(self.depth):
            children: dict[State, int] = {}
            for parent, first in beam:
                for buttons in ACTIONS:
                    child = advance(parent, buttons, stage)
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
                best_first = scored[0][2]
            if top_score >= _FINISHED_SCORE // 2:
                break
            beam = [(c, f) for s, c, f in scored[: self.beam_width] if s > _DEAD_SCORE // 2]
            if not beam:
                break
        return best_first
