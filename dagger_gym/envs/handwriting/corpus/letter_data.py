"""Convert the OCR data's original distribution, ``letter.data``, into ``ocr_letters.npz``.

``letter.data`` (Taskar, Guestrin & Koller, 2003; the handwritten words of Rob Kassel's MIT
collection) is a tab-separated text file, one character a line, with the fields

    id, letter, next_id, word_id, position, fold, p_0_0, p_0_1, ..., p_15_7

``next_id`` is the id of the word's next character, -1 at its last one; the 128 pixels are the
16x8 image, row-major, each 0 or 1. The capitalised first letter of every word is already absent
from the file. :func:`convert_letter_data` keeps the words in file order (by their first
character) and writes the arrays of :func:`~dagger_gym.envs.handwriting.corpus.save_ocr`;
nothing is pickled.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from dagger_gym.envs.handwriting.corpus.ocr import HEIGHT, N_FOLDS, WIDTH, OCRData, save_ocr

__all__ = ["LETTER_DATA_FIELDS", "convert_letter_data", "read_letter_data"]

_N_PIXELS = HEIGHT * WIDTH
LETTER_DATA_FIELDS: tuple[str, ...] = (
    "id",
    "letter",
    "next_id",
    "word_id",
    "position",
    "fold",
    *(f"p_{row}_{col}" for row in range(HEIGHT) for col in range(WIDTH)),
)
"""The columns of ``letter.data``, in order (134 of them)."""


@dataclass(frozen=True)
class _Character:
    line: int
    next_id: int
    word_id: int
    fold: int
    label: int
    pixels: np.ndarray


def _integer(text: str, name: str, where: str) -> int:
    try:
        return int(text)
    except ValueError:
        raise ValueError(f"{where}: the field {name} must be an integer, got {text!r}.") from None


def _pixels(fields: list[str], where: str) -> np.ndarray:
    joined = "".join(fields)
    if len(joined) != _N_PIXELS or joined.strip("01"):
        bad = next(i for i, value in enumerate(fields) if value not in ("0", "1"))
        raise ValueError(
            f"{where}: pixel {LETTER_DATA_FIELDS[6 + bad]} must be 0 or 1, got {fields[bad]!r}."
        )
    return np.frombuffer(joined.encode("ascii"), dtype=np.uint8) - ord("0")


def _parse_line(text: str, line: int, where: str) -> tuple[int, _Character]:
    # Some copies end each line with a tab: an empty last field is not a pixel.
    fields = text.rstrip("\r\n").rstrip("\t ").split("\t")
    if len(fields) != len(LETTER_DATA_FIELDS):
        raise ValueError(
            f"{where}: expected {len(LETTER_DATA_FIELDS)} tab-separated fields (id, letter, "
            f"next_id, word_id, position, fold, then {_N_PIXELS} pixels), got {len(fields)}."
        )
    letter = fields[1]
    if len(letter) != 1 or not "a" <= letter <= "z":
        raise ValueError(f"{where}: the letter must be one of a-z, got {letter!r}.")
    fold = _integer(fields[5], "fold", where)
    if not 0 <= fold < N_FOLDS:
        raise ValueError(f"{where}: the fold must be 0..{N_FOLDS - 1}, got {fold}.")
    _integer(fields[4], "position", where)
    character = _Character(
        line=line,
        next_id=_integer(fields[2], "next_id", where),
        word_id=_integer(fields[3], "word_id", where),
        fold=fold,
        label=ord(letter) - ord("a"),
        pixels=_pixels(fields[6:], where),
    )
    return _integer(fields[0], "id", where), character


def _read_characters(path: Path) -> dict[int, _Character]:
    characters: dict[int, _Character] = {}
    with path.open(encoding="ascii", errors="replace") as handle:
        for number, text in enumerate(handle, start=1):
            if not text.strip():
                continue
            where = f"{path}, line {number}"
            identifier, character = _parse_line(text, number, where)
            if identifier in characters:
                first = characters[identifier].line
                raise ValueError(f"{where}: the id {identifier} was already used on line {first}.")
            characters[identifier] = character
    if not characters:
        raise ValueError(f"{path} holds no characters: is it letter.data?")
    return characters


def _chain_words(characters: dict[int, _Character], path: Path) -> list[list[_Character]]:
    for identifier, character in characters.items():
        if character.next_id != -1 and character.next_id not in characters:
            raise ValueError(
                f"{path}, line {character.line}: next_id {character.next_id} of character "
                f"{identifier} is not the id of any line (-1 ends a word)."
            )
    successors = {c.next_id for c in characters.values() if c.next_id != -1}
    words: list[list[_Character]] = []
    reached: set[int] = set()
    for identifier, first in characters.items():  # file order: dicts keep insertion order
        if identifier in successors:
            continue
        word, current = [first], identifier
        reached.add(identifier)
        while characters[current].next_id != -1:
            current = characters[current].next_id
            later = characters[current]
            if current in reached:
                raise ValueError(
                    f"{path}, line {later.line}: the character is reached twice by next_id "
                    "links (two characters name it as their successor, or a cycle)."
                )
            if (later.word_id, later.fold) != (first.word_id, first.fold):
                raise ValueError(
                    f"{path}, line {later.line}: the character continues the word of line "
                    f"{first.line} (word_id {first.word_id}, fold {first.fold}) but has "
                    f"word_id {later.word_id} and fold {later.fold}."
                )
            reached.add(current)
            word.append(later)
        words.append(word)
    if len(reached) != len(characters):
        line = min(c.line for i, c in characters.items() if i not in reached)
        raise ValueError(
            f"{path}, line {line}: the character is on no word starting at a character that no "
            "next_id names (a cycle of next_id links)."
        )
    return words


def read_letter_data(path: str | os.PathLike[str]) -> OCRData:
    """Read ``letter.data`` into :class:`~dagger_gym.envs.handwriting.corpus.OCRData`.

    Words are the chains of characters linked by ``next_id`` (-1 ends one), kept in the order of
    their first characters in the file; every character of a word must share its ``word_id`` and
    fold. ``position`` is read but not needed.

    Args:
        path: The text file.

    Returns:
        The words, in file order.

    Raises:
        FileNotFoundError: If the file does not exist.
        ValueError: For a malformed line (naming the file and line number), a repeated id, a
            ``next_id`` that names no line, or characters of one word in different folds.
    """
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"No letter.data at {path}.")
    words = _chain_words(_read_characters(path), path)
    chars = [character for word in words for character in word]
    return OCRData(
        images=np.stack([c.pixels for c in chars]).reshape(len(chars), HEIGHT, WIDTH),
        labels=np.array([c.label for c in chars], dtype=np.int64),
        word_lengths=np.array([len(word) for word in words], dtype=np.int64),
        folds=np.array([word[0].fold for word in words], dtype=np.int64),
    )


def convert_letter_data(
    src: str | os.PathLike[str], dst: str | os.PathLike[str]
) -> tuple[Path, OCRData]:
    """Convert ``letter.data`` to ``ocr_letters.npz``, the file the handwriting env reads.

    The archive holds ``pixels`` (n_chars, 16) uint8 (``numpy.packbits`` of the 16x8 images,
    row-major), ``labels`` (n_chars,) uint8 (0 = 'a'), ``word_lengths`` (n_words,) int32 and
    ``folds`` (n_words,) uint8; it is written to a temporary file and renamed, so an interrupted
    conversion leaves no partial file behind.

    Args:
        src: ``letter.data``.
        dst: The ``.npz`` to write (a folder gets ``ocr_letters.npz`` inside it).

    Returns:
        The path written and the data.

    Raises:
        FileNotFoundError: If ``src`` does not exist.
        ValueError: For a malformed ``src`` (see :func:`read_letter_data`).
    """
    data = read_letter_data(src)
    destination = Path(dst)
    if destination.is_dir():
        destination = destination / "ocr_letters.npz"
    save_ocr(data, destination)  # atomically
    return destination, data
