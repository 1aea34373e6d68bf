"""The OCR handwriting data set (Taskar, Guestrin & Koller, 2003) and a synthetic stand-in.

The handwriting task of the DAgger paper (reference Figure 12, §4.2) predicts the letters of
handwritten words one after another. The data are 6,877 words (52,152 characters), each character
a 16x8 binary image of a lowercase letter, the words split into 10 folds. The original
distribution is ``letter.data``; the library reads a pickle-free conversion, ``ocr_letters.npz``,
whose location is given by an argument or by the environment variable ``DAGGER_GYM_OCR_DATA``.
The file is not shipped with the library; :func:`synthetic_ocr` generates small data in the same
format for tests and for trying things out without it.
"""

from __future__ import annotations

import hashlib
import io
import os
import zipfile
from collections.abc import Iterable
from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path

import numpy as np

from dagger_gym.atomic import atomic_file
from dagger_gym.envs.handwriting.corpus.glyphs import FONT_3X5

__all__ = [
    "ENV_VAR",
    "N_FOLDS",
    "N_LETTERS",
    "OCR_CONTENT_SHA256",
    "OCR_SHA256",
    "SYNTHETIC_VOCABULARY",
    "OCRData",
    "content_digest",
    "default_ocr_path",
    "load_ocr",
    "resolve_ocr_path",
    "save_ocr",
    "synthetic_ocr",
]

ENV_VAR = "DAGGER_GYM_OCR_DATA"
"""The environment variable holding the path of ``ocr_letters.npz``."""
OCR_SHA256 = "11eccb7e339d29aff441284cc5493fccaf5b2ed85291da1551fc8fc35e26ec78"
"""The sha256 of the reference ``ocr_letters.npz`` file."""
OCR_CONTENT_SHA256 = "ccda47bb1d36f80ddf6081ec40c4e3b1b2f78acd988096d00f9c026aad523a74"
"""The :func:`content_digest` of the reference data (what a conversion of ``letter.data`` gives)."""
N_LETTERS = 26
N_FOLDS = 10
HEIGHT, WIDTH = 16, 8
_KEYS = ("pixels", "labels", "word_lengths", "folds")

_HELP = (
    "The data are the OCR handwriting data set of Taskar, Guestrin & Koller (2003), distributed "
    "as 'letter.data' (a tab-separated text file, one character a line: id, letter, next_id, "
    "word_id, position, fold, then the 128 pixels p_0_0 .. p_15_7). Convert it once with "
    "'dagger-gym data ocr letter.data -o ocr_letters.npz' (or "
    "dagger_gym.envs.handwriting.corpus.convert_letter_data), giving the keys pixels "
    "(n_chars, 16) uint8 "
    "(numpy.packbits of the 16x8 images), labels (n_chars,), word_lengths (n_words,) and folds "
    f"(n_words,). Point the library at that file with the path argument or the environment "
    f"variable {ENV_VAR}; without it, dagger_gym.envs.handwriting.corpus.synthetic_ocr() (or "
    "HandwritingEnv(synthetic=True)) gives small generated data in the same format."
)


def _fail(message: str) -> ValueError:
    return ValueError(f"{message} {_HELP}")


def _check_ints(name: str, array: np.ndarray, ndim: int) -> None:
    if array.ndim != ndim:
        raise _fail(f"'{name}' must have {ndim} dimension(s), got shape {array.shape}.")
    if array.dtype.kind not in "iub":
        raise _fail(f"'{name}' must hold integers, got dtype {array.dtype}.")


@dataclass(frozen=True, eq=False, repr=False)
class OCRData:
    """Handwritten words: character images, their letters, and the words' lengths and folds.

    Characters are stored word after word; word ``i`` is characters
    ``word_starts[i] : word_starts[i] + word_lengths[i]``. All arrays are read-only.

    Attributes:
        images: (n_chars, 16, 8) uint8 0/1 character images.
        labels: (n_chars,) int64 letters, 0 = 'a' ... 25 = 'z'.
        word_lengths: (n_words,) int64 characters per word (each at least 1).
        folds: (n_words,) int64 fold of each word, 0..9.
        word_starts: (n_words,) int64 index of each word's first character (derived).
    """

    images: np.ndarray
    labels: np.ndarray
    word_lengths: np.ndarray
    folds: np.ndarray
    word_starts: np.ndarray = field(init=False)

    def __post_init__(self) -> None:
        """Check the arrays' shapes, dtypes and consistency; store read-only int64 copies."""
        images, labels = np.asarray(self.images), np.asarray(self.labels)
        lengths, folds = np.asarray(self.word_lengths), np.asarray(self.folds)
        _check_ints("images", images, 3)
        if images.shape[1:] != (HEIGHT, WIDTH):
            raise _fail(f"'images' must have shape (n_chars, 16, 8), got {images.shape}.")
        if images.size and (images.min() < 0 or images.max() > 1):
            raise _fail("'images' must hold 0/1 pixels.")
        for name, array in (("labels", labels), ("word_lengths", lengths), ("folds", folds)):
            _check_ints(name, array, 1)
        if labels.shape[0] != images.shape[0]:
            raise _fail(f"{labels.shape[0]} labels for {images.shape[0]} character images.")
        if folds.shape != lengths.shape:
            raise _fail(f"{folds.shape[0]} folds for {lengths.shape[0]} word lengths.")
        if lengths.size and lengths.min() < 1:
            raise _fail("Every word length must be at least 1.")
        if int(lengths.sum()) != labels.shape[0]:
            raise _fail(
                f"The word lengths sum to {int(lengths.sum())}, but there are "
                f"{labels.shape[0]} characters."
            )
        if labels.size and (labels.min() < 0 or labels.max() >= N_LETTERS):
            raise _fail(f"Labels must be letters 0..25, got values {labels.min()}..{labels.max()}.")
        if folds.size and (folds.min() < 0 or folds.max() >= N_FOLDS):
            raise _fail(f"Folds must be 0..9, got values {folds.min()}..{folds.max()}.")
        starts = np.concatenate(([0], np.cumsum(lengths)[:-1])).astype(np.int64)
        values = {
            "images": images.astype(np.uint8),
            "labels": labels.astype(np.int64),
            "word_lengths": lengths.astype(np.int64),
            "folds": folds.astype(np.int64),
            "word_starts": starts[: lengths.shape[0]],
        }
        for name, value in values.items():
            value.setflags(write=False)
            object.__setattr__(self, name, value)

    def __repr__(self) -> str:
        folds = sorted(set(self.folds.tolist()))
        return f"OCRData(n_words={self.n_words}, n_chars={self.n_chars}, folds={folds})"

    @property
    def n_chars(self) -> int:
        """The number of characters."""
        return int(self.labels.shape[0])

    @property
    def n_words(self) -> int:
        """The number of words."""
        return int(self.word_lengths.shape[0])

    @cached_property
    def pixel_rows(self) -> np.ndarray:
        """(n_chars, 128) read-only float32 pixels, row-major (computed once, then shared)."""
        rows = self.images.reshape(self.n_chars, HEIGHT * WIDTH).astype(np.float32)
        rows.setflags(write=False)
        return rows

    def word_indices(self, folds: Iterable[int]) -> np.ndarray:
        """The indices, in file order, of the words in ``folds``.

        Args:
            folds: Fold numbers, each 0..9.

        Returns:
            An int64 array of word indices.

        Raises:
            ValueError: If a fold is outside 0..9.
        """
        wanted = sorted({int(f) for f in folds})
        if any(not 0 <= f < N_FOLDS for f in wanted):
            raise ValueError(f"Folds must be in 0..9, got {wanted}.")
        return np.flatnonzero(np.isin(self.folds, wanted)).astype(np.int64)

    def select(self, folds: Iterable[int]) -> OCRData:
        """A new :class:`OCRData` holding only the words of ``folds`` (in file order).

        Args:
            folds: Fold numbers, each 0..9; e.g. ``range(9)`` for training, ``[9]`` for testing.

        Returns:
            The selected words, with their folds kept.
        """
        words = self.word_indices(folds)
        chars = np.repeat(np.isin(np.arange(self.n_words), words), self.word_lengths)
        return OCRData(
            images=self.images[chars],
            labels=self.labels[chars],
            word_lengths=self.word_lengths[words],
            folds=self.folds[words],
        )

    def word_range(self, word: int) -> np.ndarray:
        """The character indices of word ``word``."""
        start = int(self.word_starts[word])
        return np.arange(start, start + int(self.word_lengths[word]), dtype=np.int64)

    def word_text(self, word: int) -> str:
        """Word ``word``'s letters as a string, e.g. ``"ommanding"``."""
        return "".join(chr(ord("a") + int(c)) for c in self.labels[self.word_range(word)])


def default_ocr_path() -> str | None:
    """The path in ``DAGGER_GYM_OCR_DATA``, or None when that variable is unset or empty."""
    return os.environ.get(ENV_VAR) or None


def resolve_ocr_path(path: str | os.PathLike[str] | None = None) -> Path:
    """The OCR data file that :func:`load_ocr` would read for ``path``.

    Args:
        path: The file, or a folder holding ``ocr_letters.npz``; None reads the path from the
            environment variable ``DAGGER_GYM_OCR_DATA``.

    Returns:
        The path of an existing file.

    Raises:
        FileNotFoundError: If no path is given and the variable is unset, or the file is missing.
    """
    source = "the path argument"
    if path is None:
        path = default_ocr_path()
        source = f"the environment variable {ENV_VAR}"
        if path is None:
            raise FileNotFoundError(
                f"No path to the OCR data was given and {ENV_VAR} is not set. {_HELP}"
            )
    resolved = Path(path).expanduser()
    if resolved.is_dir():
        resolved = resolved / "ocr_letters.npz"
    if not resolved.is_file():
        raise FileNotFoundError(
            f"The OCR data file {resolved} (from {source}) does not exist. {_HELP}"
        )
    return resolved


def load_ocr(path: str | os.PathLike[str] | None = None, verify_checksum: bool = True) -> OCRData:
    """Load ``ocr_letters.npz``, checking its format and (by default) its sha256.

    Args:
        path: The file, or a folder holding ``ocr_letters.npz``; None reads the path from the
            environment variable ``DAGGER_GYM_OCR_DATA``.
        verify_checksum: Whether to require the reference file's sha256 (:data:`OCR_SHA256`);
            pass False for a conversion of your own in the same format.

    Returns:
        The data, every word of every fold.

    Raises:
        FileNotFoundError: If no path is given and the variable is unset, or the file is missing.
        ValueError: If the file is not an .npz archive, lacks a key, has wrong shapes, dtypes or
            inconsistent values, or (with ``verify_checksum``) a different sha256.
    """
    resolved = resolve_ocr_path(path)
    raw = resolved.read_bytes()
    try:
        with np.load(io.BytesIO(raw), allow_pickle=False) as archive:
            arrays = {key: archive[key] for key in archive.files}
    except (OSError, ValueError, EOFError, zipfile.BadZipFile, AttributeError) as error:
        raise _fail(f"{resolved} is not a readable .npz archive ({error}).") from error
    missing = [key for key in _KEYS if key not in arrays]
    if missing:
        raise _fail(f"{resolved} lacks the key(s) {missing}; it has {sorted(arrays)}.")
    pixels = arrays["pixels"]
    if pixels.dtype != np.uint8 or pixels.ndim != 2 or pixels.shape[1] != HEIGHT * WIDTH // 8:
        raise _fail(
            f"'pixels' in {resolved} must be (n_chars, 16) uint8 (packed bits), got "
            f"{pixels.shape} {pixels.dtype}."
        )
    images = np.unpackbits(pixels, axis=1)[:, : HEIGHT * WIDTH].reshape(-1, HEIGHT, WIDTH)
    try:
        data = OCRData(images, arrays["labels"], arrays["word_lengths"], arrays["folds"])
    except ValueError as error:
        raise ValueError(f"{resolved}: {error}") from error
    if verify_checksum:
        digest = hashlib.sha256(raw).hexdigest()
        # A conversion of letter.data holds the same arrays in a zip with other timestamps.
        if digest != OCR_SHA256 and content_digest(data) != OCR_CONTENT_SHA256:
            raise _fail(
                f"{resolved} has sha256 {digest}, not the reference {OCR_SHA256}, and its arrays "
                "differ from the reference's: the file is damaged or a different conversion. "
                "Fetch or convert the file again, or pass verify_checksum=False to use a "
                "conversion of your own."
            )
    return data


def content_digest(data: OCRData) -> str:
    """The sha256 of the arrays as ``ocr_letters.npz`` stores them (not of the file's bytes).

    Two files written at different times (the zip records timestamps) from the same words share
    this digest; the reference's is :data:`OCR_CONTENT_SHA256`.
    """
    digest = hashlib.sha256()
    for name, array in _stored_arrays(data).items():
        digest.update(f"{name}{array.dtype.str}{array.shape}".encode())
        digest.update(np.ascontiguousarray(array).tobytes())
    return digest.hexdigest()


def _stored_arrays(data: OCRData) -> dict[str, np.ndarray]:
    return {
        "pixels": np.packbits(data.images.reshape(data.n_chars, HEIGHT * WIDTH), axis=1),
        "labels": data.labels.astype("u1"),
        "word_lengths": data.word_lengths.astype("<i4"),
        "folds": data.folds.astype("u1"),
    }


def save_ocr(data: OCRData, path: str | os.PathLike[str]) -> Path:
    """Write ``data`` in the ``ocr_letters.npz`` format (e.g. synthetic data, or a subset).

    Args:
        data: The data to write.
        path: The file to write.

    Returns:
        The path written.
    """
    path = Path(path)
    with atomic_file(path) as handle:  # a reader never sees half a corpus
        np.savez_compressed(handle, **_stored_arrays(data))
    return path


# Twenty words whose letter sequences are predictable from their prefixes, so that the previous
# prediction helps (as in the real data, which holds 55 distinct words).
SYNTHETIC_VOCABULARY: tuple[str, ...] = (
    "commanding", "embracing", "quickly", "jovial", "zebra", "fixture", "whisper", "mystery",
    "harvest", "planet", "anchor", "vivid", "yellow", "garden", "frozen", "bucket", "journey",
    "equal", "sky", "wax",
)  # fmt: skip


def _prototypes() -> np.ndarray:
    """(26, 16, 8) glyphs: the 3x5 font scaled to 6x15 (2-pixel strokes) in a 16x8 frame."""
    glyphs = np.zeros((N_LETTERS, HEIGHT, WIDTH), dtype=np.uint8)
    glyphs[:, :15, 1:7] = np.kron(FONT_3X5, np.ones((3, 2), dtype=np.uint8))
    return glyphs


def synthetic_ocr(n_words: int = 200, seed: int = 0, noise: float = 0.1) -> OCRData:
    """Small generated data in the OCR format: noisy letter glyphs forming words.

    Each letter has a fixed prototype glyph (a 3x5 bitmap font scaled into the 16x8 frame); each
    character is its prototype shifted by up to one pixel along each axis, with every pixel
    flipped with probability ``noise``. Words are drawn uniformly from
    :data:`SYNTHETIC_VOCABULARY` (20 words, 3-10 letters), so the previous letter carries much
    information about the next one; words are spread evenly over the 10 folds at random.

    Args:
        n_words: How many words to generate (at least 1; at least 10 for every fold to be used).
        seed: The seed; the same seed gives the same data.
        noise: The probability, in [0, 0.5], that each pixel is flipped.

    Returns:
        The generated data.

    Raises:
        ValueError: If ``n_words`` < 1 or ``noise`` is outside [0, 0.5].
    """
    if int(n_words) < 1:
        raise ValueError(f"n_words must be at least 1, got {n_words!r}.")
    if not 0.0 <= float(noise) <= 0.5:
        raise ValueError(f"noise is a pixel-flip probability in [0, 0.5], got {noise!r}.")
    rng = np.random.default_rng(seed)
    vocabulary = [np.array([ord(c) - ord("a") for c in w]) for w in SYNTHETIC_VOCABULARY]
    choice = rng.integers(len(vocabulary), size=int(n_words))
    labels = np.concatenate([vocabulary[i] for i in choice]).astype(np.int64)
    lengths = np.array([len(vocabulary[i]) for i in choice], dtype=np.int64)
    folds = rng.permutation(np.arange(int(n_words)) % N_FOLDS).astype(np.int64)
    padded = np.pad(_prototypes()[labels], ((0, 0), (1, 1), (1, 1)))
    shifts = rng.integers(3, size=(labels.shape[0], 2))
    images = np.empty((labels.shape[0], HEIGHT, WIDTH), dtype=np.uint8)
    for dy in range(3):
        for dx in range(3):
            chosen = (shifts[:, 0] == dy) & (shifts[:, 1] == dx)
            images[chosen] = padded[chosen, dy : dy + HEIGHT, dx : dx + WIDTH]
    images ^= (rng.random(images.shape) < noise).astype(np.uint8)
    return OCRData(images=images, labels=labels, word_lengths=lengths, folds=folds)
