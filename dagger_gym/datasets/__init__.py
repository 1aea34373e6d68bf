"""Data sets of dagger-gym's tasks: the OCR handwriting words (:mod:`dagger_gym.datasets.ocr`)."""

from __future__ import annotations

from dagger_gym.datasets.ocr import (
    ENV_VAR,
    N_FOLDS,
    N_LETTERS,
    OCR_SHA256,
    SYNTHETIC_VOCABULARY,
    OCRData,
    default_ocr_path,
    load_ocr,
    resolve_ocr_path,
    save_ocr,
    synthetic_ocr,
)

__all__ = [
    "ENV_VAR",
    "N_FOLDS",
    "N_LETTERS",
    "OCR_SHA256",
    "SYNTHETIC_VOCABULARY",
    "OCRData",
    "default_ocr_path",
    "load_ocr",
    "resolve_ocr_path",
    "save_ocr",
    "synthetic_ocr",
]
