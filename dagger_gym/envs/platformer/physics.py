"""Exact, deterministic tile physics of the platformer, in integers.

The card names pymunk; it was measured first (pymunk 7.4, one player and six enemies on a
40-segment stage, this machine): 26 us per ``space.step``, but 9,300 us per ``space.copy()``,
the only way to clone a pymunk space. The planner clones the simulator for every node it
expands (about a hundred per decision), so one clone alone would exceed its 5 ms budget per
label. These physics are Super Mario Bros'-style tile physics instead: positions and velocities
are integers (sub-units, 1/16 of a distance unit; a tile is 256), so a state is a tuple of
seven ints, cloning is free and exact, and a replay gives bit-identical futures.

Time: one decision (5 Hz, the reference's rate) is :data:`TICKS_PER_DECISION` = 4 physics ticks
of 1/20 s. A tick accelerates, applies gravity, moves along x then along y (each move is under
one tile, so a collision needs one column or row test against the per-column solid bitmasks),
then checks contact with the enemies: landing on one from above (falling, feet above its
middle) stomps it and bounces; any other contact kills. Falling below ``y = 0`` (into a gap)
kills. Reaching the stage's goal line finishes.
"""

from __future__ import annotations

from dagger_gym.envs.platformer.stage import BUCKET, ENEMY_H, ENEMY_W, SUBUNITS, TILE, Stage

__all__ = [
    "DEAD",
    "DONE",
    "FINISHED",
    "JUMP",
    "JUMP_HELD",
    "LEFT",
    "ON_GROUND",
    "PLAYER_H",
    "PLAYER_W",
    "RIGHT",
    "RUN_SPEED",
    "SPEED",
    "TICKS_PER_DECISION",
    "WALK_SPEED",
    "State",
    "advance",
    "initial_state",
]

State = tuple[int, int, int, int, int, int, int]
"""``(x, y, vx, vy, tick, alive, flags)``: the player's bottom-left corner and velocity
(sub-units, sub-units per tick), the physics tick, a bitmask of living enemies, and
:data:`ON_GROUND` | :data:`JUMP_HELD` | :data:`DEAD` | :data:`FINISHED`."""

# Buttons, as bits of an int (the order of the MultiBinary(4) action).
LEFT, RIGHT, JUMP, SPEED = 1, 2, 4, 8
# Flags.
ON_GROUND, JUMP_HELD, DEAD, FINISHED = 1, 2, 4, 8
DONE = DEAD | FINISHED

TICKS_PER_DECISION = 4
PLAYER_W = 12 * SUBUNITS
PLAYER_H = 16 * SUBUNITS
WALK_SPEED = 72  # 90 units/s
RUN_SPEED = 120  # 150 units/s
ACCEL = 12
SKID = 24  # pushing against the current motion
FRICTION = 12
AIR_FRICTION = 4
JUMP_SPEED = 170
GRAVITY_HOLD = 14  # while rising with jump held: the longer the press, the higher the jump
GRAVITY = 40
MAX_FALL = 200
BOUNCE = 120


def initial_state(stage: Stage) -> State:
    """The player standing on the ground two tiles from the left, every enemy alive."""
    return (2 * TILE, 2 * TILE, 0, 0, 0, (1 << len(stage.enemies)) - 1, ON_GROUND)


def _horizontal_velocity(vx: int, direction: int, vmax: int, grounded: int) -> int:
    if direction > 0:
        if vx < 0:
            return min(vx + SKID, 0)
        return min(vx + ACCEL, vmax) if vx < vmax else max(vx - FRICTION, vmax)
    if direction < 0:
        if vx > 0:
            return max(vx - SKID, 0)
        return max(vx - ACCEL, -vmax) if vx > -vmax else min(vx + FRICTION, -vmax)
    friction = FRICTION if grounded else AIR_FRICTION
    return max(vx - friction, 0) if vx > 0 else min(vx + friction, 0)


def _row_mask(y: int, height: int) -> int:
    return ((1 << ((y + height - 1) // TILE + 1)) - 1) ^ ((1 << (y // TILE)) - 1)


def _move_x(x: int, y: int, vx: int, solid: tuple[int, ...]) -> tuple[int, int]:
    """Move by ``vx`` and stop at a wall; returns the new x and vx."""
    x += vx
    if x < 0:
        return 0, 0
    if y < 0:
        return x, vx
    rows = _row_mask(y, PLAYER_H)
    if vx > 0:
        col = (x + PLAYER_W - 1) // TILE
        if solid[col] & rows:
            return col * TILE - PLAYER_W, 0
    elif vx < 0:
        col = x // TILE
        if solid[col] & rows:
            return (col + 1) * TILE, 0
    return x, vx


def _move_y(x: int, y: int, vy: int, solid: tuple[int, ...]) -> tuple[int, int, int]:
    """Move by ``vy``, land or bump; returns the new y, vy and whether the player landed."""
    y += vy
    if y < 0:
        return y, vy, 0
    first, last = x // TILE, (x + PLAYER_W - 1) // TILE
    if vy <= 0:
        bit = 1 << (y // TILE)
        if (solid[first] | solid[last]) & bit:
            return (y // TILE + 1) * TILE, 0, 1
    else:
        row = (y + PLAYER_H - 1) // TILE
        if (solid[first] | solid[last]) & (1 << row):
            return row * TILE - PLAYER_H, 0, 0
    return y, vy, 0


def _contact(stage: Stage, x: int, y: int, vy: int, tick: int, alive: int) -> tuple[int, int]:
    """Enemy contacts after a tick: returns the new alive mask and 1 (stomp), -1 (killed) or 0."""
    result = 0
    for i in stage.buckets[x // (TILE * BUCKET)]:
        if not alive >> i & 1:
            continue
        enemy = stage.enemies[i]
        ex = enemy.x_at(tick)
        if x + PLAYER_W <= ex or ex + ENEMY_W <= x:
            continue
        if y + PLAYER_H <= enemy.y or enemy.y + ENEMY_H <= y:
            continue
        if vy < 0 and y - vy >= enemy.y + ENEMY_H // 2:
            alive &= ~(1 << i)
            result = 1
        else:
            return alive, -1
    return alive, result


def advance(state: State, buttons: int, stage: Stage) -> State:
    """One decision: :data:`TICKS_PER_DECISION` ticks with ``buttons`` held.

    Args:
        state: The current state (returned unchanged once dead or finished).
        buttons: :data:`LEFT` | :data:`RIGHT` | :data:`JUMP` | :data:`SPEED` bits; left and
            right together cancel. A jump starts only on the ground and only if jump was not
            already held at the previous decision (release it to jump again).
        stage: The stage being played.

    Returns:
        The state after the decision.
    """
    x, y, vx, vy, tick, alive, flags = state
    if flags & DONE:
        return state
    direction = (buttons >> 1 & 1) - (buttons & 1)
    vmax = RUN_SPEED if buttons & SPEED else WALK_SPEED
    jump = buttons & JUMP
    jump_ready = jump and not flags & JUMP_HELD
    grounded = flags & ON_GROUND
    solid = stage.solid
    for _ in range(TICKS_PER_DECISION):
        vx = _horizontal_velocity(vx, direction, vmax, grounded)
        if jump_ready and grounded:
            vy, grounded, jump_ready = JUMP_SPEED, 0, 0
        vy -= GRAVITY_HOLD if jump and vy > 0 else GRAVITY
        if vy < -MAX_FALL:
            vy = -MAX_FALL
        x, vx = _move_x(x, y, vx, solid)
        y, vy, grounded = _move_y(x, y, vy, solid)
        tick += 1
        if y < 0:
            return (x, y, vx, vy, tick, alive, DEAD)
        if stage.enemies:
            alive, contact = _contact(stage, x, y, vy, tick, alive)
            if contact < 0:
                return (x, y, vx, vy, tick, alive, DEAD)
            if contact > 0:
                vy, grounded = BOUNCE, 0
        if x + PLAYER_W >= stage.goal_x:
            return (x, y, vx, vy, tick, alive, FINISHED)
    return (x, y, vx, vy, tick, alive, grounded | (JUMP_HELD if jump else 0))
