"""Text for the numpy-drawn frames: labels, legends and numbers written into an RGB array.

The frames of the tasks are numpy arrays; their panels, bars and marks need words to be read.
Text is drawn with Pillow (a dependency of matplotlib, so always installed) in DejaVu Sans, the
font matplotlib ships (Pillow's own default font where that file is missing), antialiased and
blended into the frame. Each string is rasterised once per size and cached, so a label drawn on
every frame costs a blend.
"""

from __future__ import annotations

import importlib.util
from functools import lru_cache
from pathlib import Path
from typing import Any, Literal

import numpy as np

__all__ = ["draw_legend", "draw_text", "text_size"]

Colour = tuple[int, int, int]
Align = Literal["left", "center", "right"]


@lru_cache(maxsize=8)
def _font(size: int) -> Any:
    from PIL import ImageFont

    spec = importlib.util.find_spec("matplotlib")
    for folder in (spec.submodule_search_locations or []) if spec else []:
        path = Path(folder) / "mpl-data" / "fonts" / "ttf" / "DejaVuSans.ttf"
        if path.is_file():
            return ImageFont.truetype(str(path), size)
    try:
        return ImageFont.load_default(size)
    except TypeError:  # Pillow < 10.1: one small bitmap font
        return ImageFont.load_default()


@lru_cache(maxsize=2048)
def _mask(text: str, size: int) -> np.ndarray:
    """The coverage of ``text`` in [0, 1], shape (line height, width), float32."""
    from PIL import Image, ImageDraw

    font = _font(size)
    ascent, descent = font.getmetrics()
    width = max(int(np.ceil(font.getlength(text))), 1)
    canvas = Image.new("L", (width + 1, ascent + descent))
    ImageDraw.Draw(canvas).text((0, 0), text, font=font, fill=255)
    mask = np.asarray(canvas, dtype=np.float32) / 255.0
    mask.setflags(write=False)
    return mask


def text_size(text: str, size: int = 12) -> tuple[int, int]:
    """(height, width) in pixels of ``text`` written at ``size``."""
    height, width = _mask(text, size).shape
    return height, width


def draw_text(
    image: np.ndarray,
    text: str,
    row: int,
    col: int,
    colour: Colour,
    size: int = 12,
    align: Align = "left",
    background: Colour | None = None,
) -> int:
    """Write ``text`` into ``image`` (H, W, 3) uint8 in place; what falls outside is cut.

    Args:
        image: The frame.
        text: One line.
        row: The top of the line.
        col: Its left end (``align="left"``), centre or right end.
        colour: The ink.
        size: The font size in pixels.
        align: Which end of the line ``col`` is.
        background: A box filled behind the line first (for text over a busy picture).

    Returns:
        The line's width in pixels.
    """
    mask = _mask(text, size)
    height, width = mask.shape
    left = col - (width // 2 if align == "center" else width if align == "right" else 0)
    top, bottom = max(row, 0), min(row + height, image.shape[0])
    start, stop = max(left, 0), min(left + width, image.shape[1])
    if top >= bottom or start >= stop:
        return width
    window = image[top:bottom, start:stop]
    if background is not None:
        window[:] = background
    alpha = mask[top - row : bottom - row, start - left : stop - left, None]
    ink = np.asarray(colour, dtype=np.float32)
    window[:] = (window * (1.0 - alpha) + ink * alpha + 0.5).astype(np.uint8)
    return width


def draw_legend(
    image: np.ndarray,
    items: list[tuple[Colour, str]],
    row: int,
    col: int,
    ink: Colour,
    size: int = 12,
    right: int | None = None,
) -> int:
    """A legend: a colour swatch before each label, left to right, wrapping at ``right``.

    Args:
        image: The frame, written in place.
        items: (colour, label) pairs.
        row: The first line's top.
        col: The left end of the lines.
        ink: The labels' colour.
        size: The font size.
        right: Where lines wrap (default: the frame's right edge).

    Returns:
        The row below the last line.
    """
    right = image.shape[1] if right is None else right
    line = text_size("Ag", size)[0] + 2
    swatch = max(size - 3, 4)
    x, y = col, row
    for colour, label in items:
        width = swatch + 4 + text_size(label, size)[1] + 12
        if x > col and x + width > right:
            x, y = col, y + line
        offset = (line - swatch) // 2
        image[y + offset : y + offset + swatch, x : x + swatch] = colour
        draw_text(image, label, y, x + swatch + 4, ink, size)
        x += width
    return y + line
