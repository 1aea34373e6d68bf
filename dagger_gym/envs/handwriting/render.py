"""Drawing of :class:`~dagger_gym.envs.handwriting.HandwritingEnv` frames with numpy alone."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from dagger_gym.envs.handwriting.corpus.glyphs import letter_bitmap

__all__ = ["draw_word"]

SCALE = 4
PAD = 4
GLYPH_H, GLYPH_W = 16 * SCALE, 8 * SCALE
LETTER_H, LETTER_W = 5 * SCALE, 3 * SCALE
CELL_W = GLYPH_W + PAD
HEIGHT = PAD + GLYPH_H + PAD + LETTER_H + PAD

BACKGROUND = np.array([30, 30, 30], dtype=np.uint8)
PAPER = np.array([70, 70, 70], dtype=np.uint8)
INK = np.array([235, 235, 235], dtype=np.uint8)
FRAME = np.array([240, 200, 40], dtype=np.uint8)
RIGHT = np.array([70, 200, 90], dtype=np.uint8)
WRONG = np.array([225, 60, 60], dtype=np.uint8)


def draw_word(
    images: Sequence[np.ndarray],
    predictions: Sequence[int],
    truths: Sequence[int],
    max_length: int,
    current: int | None,
) -> np.ndarray:
    """An RGB frame: the characters shown so far, each above its predicted letter.

    Args:
        images: The (16, 8) 0/1 images of the characters seen so far.
        predictions: The letters predicted so far (one per character, or one fewer).
        truths: The true letters of ``images``; a prediction is drawn green if right, red if not.
        max_length: The longest word's length; it fixes the frame's width.
        current: The position of the character awaiting a prediction (framed), or None.

    Returns:
        A (96, 4 + 36 * max_length, 3) uint8 image.
    """
    frame = np.empty((HEIGHT, PAD + CELL_W * max_length, 3), dtype=np.uint8)
    frame[:] = BACKGROUND
    for i, image in enumerate(images):
        left = PAD + CELL_W * i
        glyph = np.kron(np.asarray(image, dtype=np.uint8), np.ones((SCALE, SCALE), np.uint8))
        frame[PAD : PAD + GLYPH_H, left : left + GLYPH_W] = np.where(
            glyph[..., None].astype(bool), INK, PAPER
        )
        if i == current:
            top, bottom = PAD - 2, PAD + GLYPH_H + 1
            frame[top : bottom + 1, left - 2 : left] = FRAME
            frame[top : bottom + 1, left + GLYPH_W : left + GLYPH_W + 2] = FRAME
            frame[top : top + 2, left - 2 : left + GLYPH_W + 2] = FRAME
            frame[bottom - 1 : bottom + 1, left - 2 : left + GLYPH_W + 2] = FRAME
        if i < len(predictions):
            color = RIGHT if predictions[i] == truths[i] else WRONG
            top, offset = 2 * PAD + GLYPH_H, left + (GLYPH_W - LETTER_W) // 2
            mask = letter_bitmap(predictions[i], SCALE).astype(bool)
            frame[top : top + LETTER_H, offset : offset + LETTER_W][mask] = color
    return frame
