"""The handwriting task's corpus: the OCR words (:mod:`dagger_gym.envs.handwriting.corpus.ocr`).

:mod:`dagger_gym.envs.handwriting.corpus.letter_data` converts the words' original distribution,
``letter.data``, into the ``ocr_letters.npz`` the handwriting env reads.
"""

from __future__ import annotations

from dagger_gym.envs.handwriting.corpus.letter_data import (
    LETTER_DATA_FIELDS,
    convert_letter_data,
    read_letter_data,
)
from dagger_gym.envs.handwriting.corpus.ocr import (
    ENV_VAR,
    N_FOLDS,
    N_LETTERS,
    OCR_CONTENT_SHA256,
    OCR_SHA256,
    SYNTHETIC_VOCABULARY,
    OCRData,
    content_digest,
    default_ocr_path,
    load_ocr,
    resolve_ocr_path,
    save_ocr,
    synthetic_ocr,
)

__all__ = [
    "ENV_VAR",
    "LETTER_DATA_FIELDS",
    "N_FOLDS",
    "N_LETTERS",
    "OCR_CONTENT_SHA256",
    "OCR_SHA256",
    "SYNTHETIC_VOCABULARY",
    "OCRData",
    "content_digest",
    "convert_letter_data",
    "default_ocr_path",
    "load_ocr",
    "read_letter_data",
    "resolve_ocr_path",
    "save_ocr",
    "synthetic_ocr",
]
