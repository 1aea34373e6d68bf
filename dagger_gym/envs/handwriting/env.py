"""Handwriting recognition as sequential prediction: ``DaggerGym/Handwriting-v0``."""

from __future__ import annotations

import copy
import functools
import os
from collections.abc import Sequence
from typing import Any, ClassVar, Literal

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from dagger_gym.envs.cloning import GENERATOR_KEY, generator_state, restore_generator_state
from dagger_gym.envs.handwriting.corpus.ocr import (
    N_FOLDS,
    N_LETTERS,
    OCRData,
    load_ocr,
    resolve_ocr_path,
    synthetic_ocr,
)
from dagger_gym.envs.handwriting.render import draw_word
from dagger_gym.info_keys import TASK_METRICS_KEY

__all__ = ["N_PIXELS", "N_SYMBOLS", "START", "TEST_FOLDS", "TRAIN_FOLDS", "HandwritingEnv"]

N_PIXELS = 128
"""Pixels per character (16 rows x 8 columns, row-major)."""
START = N_LETTERS
"""The history symbol standing for "before the word's first character"."""
N_SYMBOLS = N_LETTERS + 1
"""Length of one history one-hot: the 26 letters and :data:`START`."""
TRAIN_FOLDS: tuple[int, ...] = tuple(range(N_FOLDS - 1))
"""The default folds of an env: 0-8 (the paper trains on 9 folds)."""
TEST_FOLDS: tuple[int, ...] = (N_FOLDS - 1,)
"""The held-out fold, 9: an evaluation env uses ``folds=TEST_FOLDS``."""


@functools.lru_cache(maxsize=4)
def _load_cached(path: str, mtime_ns: int, size: int) -> OCRData:
    # Keyed on the file's identity so that the envs of a vector env share one read-only copy.
    return load_ocr(path)


@functools.lru_cache(maxsize=1)
def _synthetic_default() -> OCRData:
    return synthetic_ocr()


def _resolve_data(
    data: OCRData | None, data_path: str | os.PathLike[str] | None, synthetic: bool
) -> OCRData:
    if sum((data is not None, data_path is not None, bool(synthetic))) > 1:
        raise ValueError(
            "Give at most one of data, data_path and synthetic=True: they are alternative "
            "sources of the words."
        )
    if data is not None:
        if not isinstance(data, OCRData):
            raise TypeError(
                f"data must be a dagger_gym.envs.handwriting.corpus.OCRData (from load_ocr() or "
                f"synthetic_ocr()), got {type(data).__name__}."
            )
        return data
    if synthetic:
        return _synthetic_default()
    path = resolve_ocr_path(data_path)  # None: the variable's path, named as its source
    stat = path.stat()
    return _load_cached(str(path.resolve()), stat.st_mtime_ns, stat.st_size)


def _letter(action: Any) -> int:
    if isinstance(action, (int, np.integer)):
        letter = int(action)
    else:
        array = np.asarray(action)
        if array.size != 1 or array.dtype.kind not in "iu":
            raise ValueError(
                f"An action is one letter index 0..25 (Discrete(26)), got {action!r}; pass an "
                "int such as env.action_space.sample()."
            )
        letter = int(array.reshape(()))
    if not 0 <= letter < N_LETTERS:
        raise ValueError(f"An action is a letter index 0..25 (0 = 'a'), got {letter}.")
    return letter


class HandwritingEnv(gym.Env[np.ndarray, np.int64]):
    """Recognise a handwritten word letter by letter, seeing your own previous predictions.

    ## Description

    The handwriting recognition task of the DAgger paper (Ross, Gordon & Bagnell, AISTATS 2011,
    §5.3; thesis proposal §4.2 and Figure 12) on the OCR data set of Taskar, Guestrin & Koller
    (2003): structured prediction cast as a sequence of decisions. An episode is one word; at
    each step the agent sees the current character's 16x8 binary image together with its own
    previous predictions, and predicts the letter. Because the history features are the
    policy's *own* predictions and not the true letters, a policy trained only on correct
    histories (supervised learning) meets inputs at test time that its mistakes created; DAgger,
    SEARN and SMILe train on those inputs. ``history=0`` (or ``structure=False``) is the paper's
    "no structure" baseline: each character is classified on its own.

    ## Action Space

    ``Discrete(26)``: the predicted letter, 0 = 'a' ... 25 = 'z'.

    ## Observation Space

    ``Box(0, 1, (128 + 27 * history,), float32)``: the current character's 128 pixels (0/1,
    row-major 16 rows x 8 columns), then, for each of the last ``history`` predictions (the
    most recent first), a one-hot of length 27: the predicted letter, or index 26 ("start")
    where the prediction would come before the word's first character.

    ## Rewards

    1 for a correct letter, 0 otherwise. ``info["cost"] = 1 - reward`` is the Hamming loss of
    the step, so an episode's total cost is the number of wrong letters of the word.

    ## Starting State

    A word of the selected folds: a random one (from the env's ``np_random``) with
    ``word_order="shuffle"``, the next in file order with ``"sequential"`` (the real file is
    sorted by word, so shuffle for training); ``reset(options={"word_index": i})`` picks word
    ``i`` of the data. The history holds only "start" symbols.

    ## Episode End

    The episode terminates (``terminated=True``) after the word's last character; it is never
    truncated. The final observation shows the last character again, with the last prediction
    in the history. ``info`` then holds ``"word_accuracy"`` (1.0 if every letter was right) and
    ``"task_metrics": {"char_accuracy": correct / length, "weight": length}``, so the weighted
    mean over episodes is the character accuracy, the paper's metric. Every ``info`` holds
    ``"correct_letter"``, the true letter of the character in the returned observation.

    ## Arguments

    - ``data``: an :class:`~dagger_gym.envs.handwriting.corpus.OCRData`; or ``data_path``: the
      path of ``ocr_letters.npz``; or ``synthetic=True``:
      :func:`~dagger_gym.envs.handwriting.corpus.synthetic_ocr`'s default data. With none of
      them, the file named by ``DAGGER_GYM_OCR_DATA`` is loaded.
    - ``folds``: the folds whose words the env uses; default 0-8 (:data:`TRAIN_FOLDS`), and an
      evaluation env uses ``folds=[9]`` (:data:`TEST_FOLDS`), as in the paper's protocol.
    - ``word_order``: ``"shuffle"`` or ``"sequential"``; the latter cycles through the selected
      words in file order, so ``env.n_words`` episodes evaluate each word exactly once.
      Reseeding (``reset(seed=...)``) restarts the cycle at the first word.
    - ``history``: how many previous predictions are features (default 1, as in the paper).
    - ``structure``: False is the same as ``history=0``.
    - ``render_mode``: ``"rgb_array"`` draws the word's characters so far, each with its
      predicted letter (green if right, red if wrong), or None.

    The expert is privileged: ``env.unwrapped.expert_action()`` is the current character's true
    letter. ``get_state()``/``set_state()`` clone and restore the env (word, position,
    predictions, random generator, sequential cursor).

    ## Version History

    - v0: Initial version.
    """

    metadata: dict[str, Any] = {"render_modes": ["rgb_array"], "render_fps": 4}
    task_metric_keys: tuple[str, ...] = ("char_accuracy", "weight")
    """The keys of ``info["task_metrics"]`` at an episode's end."""
    smoke_test_kwargs: ClassVar[dict[str, Any]] = {"synthetic": True}
    """Arguments for short episodes that need no external data (the registry-wide tests)."""

    def __init__(
        self,
        data: OCRData | None = None,
        data_path: str | os.PathLike[str] | None = None,
        synthetic: bool = False,
        folds: Sequence[int] | None = None,
        word_order: Literal["shuffle", "sequential"] = "shuffle",
        history: int = 1,
        structure: bool = True,
        render_mode: Literal["rgb_array"] | None = None,
    ) -> None:
        """Create the env; see the class docstring's Arguments section."""
        if word_order not in ("shuffle", "sequential"):
            raise ValueError(f"word_order must be 'shuffle' or 'sequential', got {word_order!r}.")
        if isinstance(history, bool) or not isinstance(history, (int, np.integer)) or history < 0:
            raise ValueError(f"history must be an integer >= 0, got {history!r}.")
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode must be 'rgb_array' or None, got {render_mode!r}.")
        self.data = _resolve_data(data, data_path, synthetic)
        self.folds = tuple(sorted({int(f) for f in (TRAIN_FOLDS if folds is None else folds)}))
        self.words = self.data.word_indices(self.folds)
        if self.words.size == 0:
            raise ValueError(
                f"The data hold no word in folds {list(self.folds)}; choose folds among "
                f"{sorted(set(self.data.folds.tolist()))}."
            )
        self.words.setflags(write=False)
        self.word_order = word_order
        self.history = int(history) if structure else 0
        self.render_mode = render_mode
        self.action_space = spaces.Discrete(N_LETTERS)
        self.observation_space = spaces.Box(
            0.0, 1.0, shape=(N_PIXELS + N_SYMBOLS * self.history,), dtype=np.float32
        )
        self._rows = self.data.pixel_rows
        self._labels = self.data.labels.tolist()
        self._starts = self.data.word_starts.tolist()
        self._lengths = self.data.word_lengths.tolist()
        self._max_length = int(self.data.word_lengths.max())
        self._word: int | None = None
        self._start = 0
        self._length = 0
        self._position = 0
        self._n_correct = 0
        self._predictions: list[int] = []
        self._cursor = 0

    @property
    def n_words(self) -> int:
        """The number of words in the env's folds (episodes of one sequential pass)."""
        return int(self.words.shape[0])

    @property
    def episodes_per_pass(self) -> int:
        """Episodes that visit every word once (``n_eval_episodes="all"`` in the trainers)."""
        return self.n_words

    def _observation(self) -> np.ndarray:
        position = self._position
        pixels = self._rows[self._start + min(position, self._length - 1)]
        if not self.history:
            return pixels.copy()
        obs = np.zeros(self.observation_space.shape, dtype=np.float32)
        obs[:N_PIXELS] = pixels
        predictions = self._predictions
        for k in range(self.history):
            j = position - 1 - k
            obs[N_PIXELS + N_SYMBOLS * k + (predictions[j] if j >= 0 else START)] = 1.0
        return obs

    def _correct_letter(self) -> int:
        return self._labels[self._start + min(self._position, self._length - 1)]

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        """Start a new word.

        Args:
            seed: Seeds ``np_random`` (and restarts a sequential pass at the first word).
            options: ``{"word_index": i}`` starts word ``i`` of the data (any fold).

        Returns:
            The first observation and ``{"correct_letter", "word_index"}``.

        Raises:
            ValueError: For an unknown option or a word index out of range.
        """
        super().reset(seed=seed)
        if seed is not None:
            self._cursor = 0
        options = dict(options or {})
        unknown = set(options) - {"word_index"}
        if unknown:
            raise ValueError(
                f"Unknown reset option(s) {sorted(unknown)}; the only one is word_index."
            )
        if "word_index" in options:
            word = int(options["word_index"])
            if not 0 <= word < self.data.n_words:
                raise ValueError(f"word_index must be in 0..{self.data.n_words - 1}, got {word}.")
        elif self.word_order == "shuffle":
            word = int(self.words[self.np_random.integers(self.n_words)])
        else:
            word = int(self.words[self._cursor])
            self._cursor = (self._cursor + 1) % self.n_words
        self._begin(word, [])
        return self._observation(), {"correct_letter": self._correct_letter(), "word_index": word}

    def _begin(self, word: int, predictions: list[int]) -> None:
        self._word = word
        self._start = self._starts[word]
        self._length = self._lengths[word]
        self._predictions = predictions
        self._position = len(predictions)
        labels = self._labels[self._start : self._start + self._position]
        self._n_correct = sum(p == t for p, t in zip(predictions, labels, strict=True))

    def step(self, action: Any) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        """Predict the current character's letter.

        Args:
            action: The letter, 0..25.

        Returns:
            Observation, reward (1.0 if right), terminated (after the last letter), truncated
            (always False) and info (see the class docstring).

        Raises:
            RuntimeError: Before the first reset or after the word's end.
            ValueError: If ``action`` is not a letter index.
        """
        if self._word is None or self._position >= self._length:
            raise RuntimeError(
                "step() needs a word in progress: call reset() first, and again after each "
                "episode's end."
            )
        letter = _letter(action)
        reward = 1.0 if letter == self._labels[self._start + self._position] else 0.0
        self._predictions.append(letter)
        self._position += 1
        self._n_correct += int(reward)
        terminated = self._position == self._length
        info: dict[str, Any] = {"correct_letter": self._correct_letter(), "cost": 1.0 - reward}
        if terminated:
            info["word_accuracy"] = float(self._n_correct == self._length)
            info[TASK_METRICS_KEY] = {
                "char_accuracy": self._n_correct / self._length,
                "weight": float(self._length),
            }
        return self._observation(), reward, terminated, False, info

    def expert_action(self) -> int:
        """The privileged expert: the true letter of the character now observed.

        Raises:
            RuntimeError: Before the first reset.
        """
        if self._word is None:
            raise RuntimeError("expert_action() needs a word in progress: call reset() first.")
        return self._correct_letter()

    def get_state(self) -> dict[str, Any]:
        """A deep copy of everything that decides the env's future, for :meth:`set_state`."""
        return copy.deepcopy(
            {
                "word_index": self._word,
                "position": self._position,
                "predictions": tuple(self._predictions),
                GENERATOR_KEY: generator_state(self.np_random),
                "cursor": self._cursor,
                "n_words": self.n_words,
            }
        )

    def set_state(self, state: dict[str, Any]) -> None:
        """Restore a state from :meth:`get_state` (of this env or one built the same way).

        Raises:
            ValueError: If the state does not fit this env (other data or folds, or altered).
        """
        keys = {"word_index", "position", "predictions", GENERATOR_KEY, "cursor", "n_words"}
        if not isinstance(state, dict) or set(state) != keys:
            raise ValueError("set_state() takes a dict returned by HandwritingEnv.get_state().")
        word, predictions = state["word_index"], [int(p) for p in state["predictions"]]
        fits = state["n_words"] == self.n_words and 0 <= state["cursor"] < self.n_words
        if word is not None:
            fits = fits and 0 <= word < self.data.n_words
            fits = fits and len(predictions) == state["position"] <= self._lengths[word]
            fits = fits and all(0 <= p < N_LETTERS for p in predictions)
        if not fits:
            raise ValueError(
                "This state does not fit this env: restore states only into an env built with "
                "the same data and folds as the one that produced them."
            )
        restore_generator_state(self.np_random, state[GENERATOR_KEY])
        self._cursor = int(state["cursor"])
        if word is None:
            self._word, self._position, self._predictions = None, 0, []
        else:
            self._begin(int(word), predictions)

    def render(self) -> np.ndarray | None:
        """The word so far as an RGB image (``render_mode="rgb_array"``), else None."""
        if self.render_mode != "rgb_array":
            return None
        if self._word is None:
            return draw_word([], [], [], self._max_length, current=None)
        shown = min(self._position + 1, self._length)
        chars = range(self._start, self._start + shown)
        return draw_word(
            [self.data.images[c] for c in chars],
            list(self._predictions),
            [self._labels[c] for c in chars],
            self._max_length,
            current=self._position if self._position < self._length else None,
        )
