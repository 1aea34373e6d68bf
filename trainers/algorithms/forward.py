"""Forward training: a non-stationary policy trained one time step at a time (reference §4.1)."""

from __future__ import annotations

import math
import warnings
from typing import Any

import numpy as np
import torch

from dagger_gym.policies import NonStationaryPolicy
from dagger_gym.trainers.imitation.arguments import refuse_hedge
from dagger_gym.trainers.imitation.base import ImitationAlgorithm, round_only_defaults
from dagger_gym.trainers.loop.protocol import Rows

__all__ = ["ForwardTraining"]


class ForwardTraining(ImitationAlgorithm):
    """Forward training (Ross & Bagnell 2010): policy t learns on the states policies 1..t-1 reach.

    The policies are trained in order, from the first time step to the last.

    Round j runs the trained components for the steps before block j, then lets the expert act
    through block j while recording (state, expert action), then cuts the episode (resets that
    env); the round's data train component j. With ``steps_per_policy=1`` this is the
    reference's algorithm, one policy per time step, which needs T rounds and is impractical
    for long horizons (as §4.1 says); ``steps_per_policy=k`` trains one policy per block of k
    steps, so a horizon of T steps takes T/k rounds. Steps past the last block use the last
    policy. Training ends after the last block, even if ``total_timesteps`` is not used up.

    The budget: round j records ``steps_per_round`` labels from episodes that each run j blocks
    (j - 1 of roll-in, one recorded), so B blocks cost about ``steps_per_round * B (B + 1) / 2``
    env steps (less where episodes end early). Left out, ``steps_per_policy`` is chosen at the
    first ``learn`` from the horizon and the budget: the most blocks B the budget covers, each of
    ``ceil(T / B)`` steps, so that every time step gets a trained policy (with 6,000 steps and
    1,000 labels per round on CartPole's 500 steps: B = 3 blocks of 167 steps). Given
    explicitly and larger than the budget covers, ``learn`` warns with that arithmetic: the
    blocks left untrained would act with their initial weights.

    ``steps_per_round`` counts the *labels* (recorded states) per round; ``total_timesteps``
    counts env steps, roll-ins included. ``predict`` needs the time step: pass the returned
    ``state`` back with ``episode_start`` (as ``evaluate_policy`` does), like a recurrent policy.

    Args:
        policy: The components' policy (``"MlpPolicy"``, ...).
        env: An env id, a Gymnasium env or a VecEnv (with early resets allowed, as SB3's
            ``Monitor`` does by default).
        expert: The expert (default: the one shipped for the task).
        horizon: The episode length T in steps (default: the env's ``max_episode_steps``).
        steps_per_policy: Steps each policy covers (block length); None: chosen from the
            horizon and the budget at the first ``learn``.
        warm_start: Initialise policy j from policy j-1's weights.
        **kwargs: See :class:`~dagger_gym.trainers.imitation.base.ImitationAlgorithm`; the default
        learner
            fits each policy on its round's data (``"ogd"`` without decay), and ``return_best``
            defaults to False.
    """

    def __init__(
        self,
        policy: Any,
        env: Any,
        expert: Any = None,
        horizon: int | None = None,
        steps_per_policy: int | None = None,
        warm_start: bool = True,
        **kwargs: Any,
    ) -> None:
        if steps_per_policy is not None and (
            isinstance(steps_per_policy, bool)
            or not isinstance(steps_per_policy, int)
            or steps_per_policy < 1
        ):
            raise ValueError(
                f"steps_per_policy must be an integer >= 1 or None, got {steps_per_policy!r}."
            )
        if horizon is not None and horizon < 1:
            raise ValueError(f"horizon must be a positive number of steps, got {horizon}.")
        self.horizon = horizon
        self.auto_blocks = steps_per_policy is None
        self.steps_per_policy = 0 if steps_per_policy is None else int(steps_per_policy)
        self.warm_start = warm_start
        refuse_hedge(type(self).__name__, kwargs.get("learner"))
        super().__init__(policy, env, expert, **round_only_defaults(kwargs))

    def _setup_model(self) -> None:
        if not (
            isinstance(self.policy_class, type)
            and issubclass(self.policy_class, NonStationaryPolicy)
        ):
            self.horizon = self.horizon or self._episode_limit()
            if not self.steps_per_policy:
                self.steps_per_policy = self.horizon  # one block until learn knows the budget
            self.policy_kwargs = {
                "horizon": math.ceil(self.horizon / self.steps_per_policy),
                "component_class": self.policy_class,
                "component_kwargs": dict(self.policy_kwargs),
                "steps_per_component": self.steps_per_policy,
            }
            self.policy_class = NonStationaryPolicy  # type: ignore[assignment]
        super()._setup_model()

    def _before_learn(self, total_timesteps: int) -> None:
        """Choose the blocks from the budget (``steps_per_policy=None``), or warn."""
        if self._finished():
            warnings.warn(
                f"ForwardTraining has trained all its {self.n_policies} policies (one per block "
                f"of {self.steps_per_policy} steps), so learn() collects nothing more. To train "
                "further, start a new ForwardTraining with more blocks (a smaller "
                "steps_per_policy, or a larger budget at its first learn).",
                stacklevel=3,
            )
            return
        if self._round > 0:
            return
        budget = total_timesteps - self.num_timesteps
        horizon = int(self.horizon or self._episode_limit())
        if self.auto_blocks:
            blocks = max(1, min(horizon, _blocks_within(budget, self.steps_per_round)))
            self.steps_per_policy = math.ceil(horizon / blocks)
            self.policy_kwargs["horizon"] = math.ceil(horizon / self.steps_per_policy)
            self.policy_kwargs["steps_per_component"] = self.steps_per_policy
            self.policy = NonStationaryPolicy(  # type: ignore[assignment]
                self.observation_space, self.action_space, self.lr_schedule, **self.policy_kwargs
            ).to(self.device)
            self._attached = None
            if self.verbose >= 1:
                print(
                    f"ForwardTraining: {budget} steps at {self.steps_per_round} labels per round "
                    f"cover {blocks} blocks of {self.steps_per_policy} steps (horizon {horizon})."
                )
            return
        needed = self.steps_per_round * self.n_policies * (self.n_policies + 1) // 2
        if needed > budget:
            covered = _blocks_within(budget, self.steps_per_round)
            warnings.warn(
                f"ForwardTraining has {self.n_policies} blocks of {self.steps_per_policy} steps; "
                f"training them all takes about {self.steps_per_round} x {self.n_policies} x "
                f"{self.n_policies + 1} / 2 = {needed} env steps, and learn() has {budget}: "
                f"about {covered} blocks will be trained and the later time steps will act "
                "with untrained policies. Raise total_timesteps, or leave steps_per_policy "
                "out to choose it from the budget.",
                stacklevel=3,
            )

    def _episode_limit(self) -> int:
        spec = self.env.get_attr("spec", [0])[0] if self.env is not None else None
        limit = getattr(spec, "max_episode_steps", None)
        if not limit:
            raise ValueError(
                "ForwardTraining needs the horizon T: pass horizon=... (the env has no "
                "max_episode_steps)."
            )
        return int(limit)

    @property
    def n_policies(self) -> int:
        """The number of policies (blocks of ``steps_per_policy`` steps)."""
        return int(self.policy.horizon)  # type: ignore[attr-defined]

    def _finished(self) -> bool:
        return self._round >= self.n_policies

    # ------------------------------------------------------------------ a round
    @property
    def _block(self) -> int:
        """The block trained this round (0-based)."""
        return self._round - 1

    def _blocks(self) -> np.ndarray:
        assert self.collector is not None
        return self.collector.episode_steps // self.steps_per_policy

    ends_rounds_itself = True  # a round is this block's labels, not env steps
    collects_remotely = False  # it cuts episodes (end_episode) as collection goes

    def _round_progress(self, recorded: int, steps_taken: int) -> int:
        return recorded

    def _behaviour_actions(self, obs: Any, labels: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        from_expert = self._blocks() >= self._block
        if from_expert.all():
            return labels, from_expert
        actions, _ = self.policy.predict(
            obs,
            state=(self.collector.episode_steps.copy(),),
            deterministic=True,  # type: ignore[union-attr]
        )
        return self._mix(labels, np.asarray(actions), from_expert), from_expert

    def _record(self, obs: Any, labels: np.ndarray, keep: np.ndarray) -> Rows | None:
        return self._record_rows(obs, labels, keep & (self._blocks() == self._block))

    def _after_step(self) -> None:
        """Cut the episodes that left the block being trained: nothing after it is needed."""
        assert self.collector is not None
        for index in np.flatnonzero(self._blocks() > self._block):
            self.collector.end_episode(int(index))

    def _update_policy(self, new_indices: np.ndarray) -> dict[str, float]:
        """Fit policy j (this round's block) on this round's data."""
        assert self.dataset is not None and self.learner is not None
        policy: NonStationaryPolicy = self.policy  # type: ignore[assignment]
        block = self._block
        if self.warm_start and block > 0:
            policy.component(block).load_state_dict(policy.component(block - 1).state_dict())
        self._attach_learner()
        stats = self.learner.update(self.dataset, new_indices, self._round)
        stats["policy_index"] = block
        return stats

    def _warm_start_refusal(self) -> str | None:
        return (
            "forward training fits policy j on the states its round reaches at block j's time "
            "steps, so data collected before its first round has no block to train. Pretrain "
            "with BC(...).fit(dataset), or continue the run that wrote the file with "
            "resume(folder)."
        )

    def _trained_module(self) -> tuple[torch.nn.Module, torch.optim.Optimizer | None]:
        """The policy of this round's block, with its own optimizer."""
        policy: NonStationaryPolicy = self.policy  # type: ignore[assignment]
        return policy.component(self._block), policy.optimizer_for(self._block)


def _blocks_within(budget: int, labels_per_round: int) -> int:
    """The most blocks B with ``labels_per_round * B (B + 1) / 2 <= budget``."""
    blocks = int((math.sqrt(1.0 + 8.0 * budget / labels_per_round) - 1.0) / 2.0)
    while labels_per_round * (blocks + 1) * (blocks + 2) // 2 <= budget:
        blocks += 1
    while blocks > 0 and labels_per_round * blocks * (blocks + 1) // 2 > budget:
        blocks -= 1
    return blocks
