"""A tiny 3x5 bitmap font of the 26 lowercase letters.

It draws predicted letters in :meth:`dagger_gym.envs.handwriting.HandwritingEnv.render` (no font
files needed) and gives :func:`~dagger_gym.envs.handwriting.corpus.synthetic_ocr` its
prototype glyphs.
"""

from __future__ import annotations

import numpy as np

__all__ = ["FONT_3X5", "letter_bitmap"]

# One entry per letter a..z: five rows of three columns, "#" = ink.
_ROWS: tuple[str, ...] = (
    ".#. #.# ### #.# #.#",  # a
    "##. #.# ##. #.# ##.",  # b
    ".## #.. #.. #.. .##",  # c
    "##. #.# #.# #.# ##.",  # d
    "### #.. ##. #.. ###",  # e
    "### #.. ##. #.. #..",  # f
    ".## #.. #.# #.# .##",  # g
    "#.# #.# ### #.# #.#",  # h
    "### .#. .#. .#. ###",  # i
    "..# ..# ..# #.# .#.",  # j
    "#.# #.# ##. #.# #.#",  # k
    "#.. #.. #.. #.. ###",  # l
    "#.# ### ### #.# #.#",  # m
    "##. #.# #.# #.# #.#",  # n
    ".#. #.# #.# #.# .#.",  # o
    "##. #.# ##. #.. #..",  # p
    ".#. #.# #.# ##. .##",  # q
    "##. #.# ##. #.# #.#",  # r
    ".## #.. .#. ..# ##.",  # s
    "### .#. .#. .#. .#.",  # t
    "#.# #.# #.# #.# ###",  # u
    "#.# #.# #.# #.# .#.",  # v
    "#.# #.# ### ### #.#",  # w
    "#.# #.# .#. #.# #.#",  # x
    "#.# #.# .#. .#. .#.",  # y
    "### ..# .#. #.. ###",  # z
)

FONT_3X5: np.ndarray = np.array(
    [[[ch == "#" for ch in row] for row in letter.split()] for letter in _ROWS], dtype=np.uint8
)
"""(26, 5, 3) uint8 array: ``FONT_3X5[k]`` is letter ``k`` (0 = 'a') as a 5x3 bitmap."""
FONT_3X5.setflags(write=False)


def letter_bitmap(letter: int, scale: int = 1) -> np.ndarray:
    """Letter ``letter`` (0 = 'a' ... 25 = 'z') as a (5*scale, 3*scale) uint8 0/1 bitmap.

    Args:
        letter: The letter's index, 0..25.
        scale: How many pixels each font pixel becomes along each axis.

    Returns:
        The scaled bitmap.

    Raises:
        ValueError: If ``letter`` is not in 0..25 or ``scale`` is below 1.
    """
    if not 0 <= int(letter) < 26:
        raise ValueError(f"letter must be in 0..25 (0 = 'a'), got {letter!r}.")
    if scale < 1:
        raise ValueError(f"scale must be a positive integer, got {scale!r}.")
    return np.kron(FONT_3X5[int(letter)], np.ones((scale, scale), dtype=np.uint8))
