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


def advance(state: State, buttons: int, stage: Stage) -> State:  # noqa: C901 (one loop, see below)
    """One decision: :data:`TICKS_PER_DECISION` ticks with ``buttons`` held.

    Args:
        state: The current state (returned unchanged once dead or finished).
        buttons: :data:`LEFT` | :data:`RIGHT` | :data:`JUMP` | :data:`SPEED` bits; left and
            right together cancel. A jump starts only on the ground and only if jump was not
            already held at the previous decision (release it to jump again).
        stage: The stage being played.

    Returns:
        The state after the decision.

    The tick's steps are written out in this one loop rather than as helper functions: the
    planner calls it about 300 times per label, and the calls cost a third of its time (the
    helper version was 1.5x slower on 93,000 recorded transitions with the same results).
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
    enemies = stage.enemies
    goal = stage.goal_x - PLAYER_W
    for _ in range(TICKS_PER_DECISION):
        # Horizontal velocity: accelerate towards the pressed direction, skid or brake.
        if direction > 0:
            if vx < 0:
                vx = min(vx + SKID, 0)
            else:
                vx = min(vx + ACCEL, vmax) if vx < vmax else max(vx - FRICTION, vmax)
        elif direction < 0:
            if vx > 0:
                vx = max(vx - SKID, 0)
            else:
                vx = max(vx - ACCEL, -vmax) if vx > -vmax else min(vx + FRICTION, -vmax)
        else:
            friction = FRICTION if grounded else AIR_FRICTION
            vx = max(vx - friction, 0) if vx > 0 else min(vx + friction, 0)
        if jump_ready and grounded:
            vy, grounded, jump_ready = JUMP_SPEED, 0, 0
        vy -= GRAVITY_HOLD if jump and vy > 0 else GRAVITY
        if vy < -MAX_FALL:
            vy = -MAX_FALL
        # Move along x and stop at a wall.
        x += vx
        if x < 0:
            x = vx = 0
        elif y >= 0 and vx:
            rows = ((1 << ((y + PLAYER_H - 1) // TILE + 1)) - 1) ^ ((1 << (y // TILE)) - 1)
            if vx > 0:
                col = (x + PLAYER_W - 1) // TILE
                if solid[col] & rows:
                    x, vx = col * TILE - PLAYER_W, 0
            else:
                col = x // TILE
                if solid[col] & rows:
                    x, vx = (col + 1) * TILE, 0
        # Move along y: land or bump.
        y += vy
        grounded = 0
        if y >= 0:
            columns = solid[x // TILE] | solid[(x + PLAYER_W - 1) // TILE]
            if vy <= 0:
                if columns & (1 << (y // TILE)):
                    y, vy, grounded = (y // TILE + 1) * TILE, 0, 1
            else:
                row = (y + PLAYER_H - 1) // TILE
                if columns & (1 << row):
                    y, vy = row * TILE - PLAYER_H, 0
        tick += 1
        if y < 0:
            return (x, y, vx, vy, tick, alive, DEAD)
        if enemies:
            alive, contact = _contact(stage, x, y, vy, tick, alive)
            if contact < 0:
                return (x, y, vx, vy, tick, alive, DEAD)
            if contact > 0:
                vy, grounded = BOUNCE, 0
        if x >= goal:
            return (x, y, vx, vy, tick, alive, FINISHED)
    return (x, y, vx, vy, tick, alive, grounded | (JUMP_HELD if jump else 0))
