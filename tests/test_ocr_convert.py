"""``dagger-gym data ocr``: letter.data (Taskar, Guestrin & Koller, 2003) to ocr_letters.npz."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from support import real_ocr_data, run_cli

from dagger_gym.envs.handwriting import HandwritingEnv
from dagger_gym.envs.handwriting.corpus import (
    ENV_VAR,
    LETTER_DATA_FIELDS,
    OCR_CONTENT_SHA256,
    OCRData,
    content_digest,
    convert_letter_data,
    load_ocr,
    read_letter_data,
    save_ocr,
    synthetic_ocr,
)

REAL_DATA = real_ocr_data()


def letter_data_lines(
    data: OCRData, words: range | list[int], trailing_tab: bool = True
) -> list[str]:
    """``data``'s words as letter.data lines (1-based ids and word ids, as the original)."""
    lines, identifier = [], 1
    for word_id, word in enumerate(words, start=1):
        chars = data.word_range(word)
        for position, char in enumerate(chars, start=1):
            next_id = identifier + 1 if position < len(chars) else -1
            letter = chr(ord("a") + int(data.labels[char]))
            pixels = "\t".join(str(int(p)) for p in data.images[char].reshape(-1))
            fold = int(data.folds[word])
            tail = "\t" if trailing_tab else ""
            lines.append(
                f"{identifier}\t{letter}\t{next_id}\t{word_id}\t{position}\t{fold}\t{pixels}{tail}\n"
            )
            identifier += 1
    return lines


def assert_same_words(loaded: OCRData, source: OCRData, words: list[int]) -> None:
    chars = np.concatenate([source.word_range(w) for w in words])
    np.testing.assert_array_equal(loaded.images, source.images[chars])
    np.testing.assert_array_equal(loaded.labels, source.labels[chars])
    np.testing.assert_array_equal(loaded.word_lengths, source.word_lengths[words])
    np.testing.assert_array_equal(loaded.folds, source.folds[words])


def test_the_cli_converts_a_small_letter_data(tmp_path: Path) -> None:
    source = synthetic_ocr(n_words=12, seed=2)
    letter_data = tmp_path / "letter.data"
    letter_data.write_text("".join(letter_data_lines(source, range(12))))
    output = tmp_path / "ocr_letters.npz"
    result = run_cli("data", "ocr", str(letter_data), "-o", str(output))
    assert result.returncode == 0, result.stderr
    assert "12 words" in result.stdout and f"{source.n_chars} characters" in result.stdout
    assert ENV_VAR in result.stdout and "differ from the reference" in result.stdout
    with np.load(output, allow_pickle=False) as archive:
        arrays = {key: archive[key] for key in archive.files}
    assert {key: (a.dtype, a.shape) for key, a in arrays.items()} == {
        "pixels": (np.uint8, (source.n_chars, 16)),
        "labels": (np.uint8, (source.n_chars,)),
        "word_lengths": (np.int32, (12,)),
        "folds": (np.uint8, (12,)),
    }
    unpacked = np.unpackbits(arrays["pixels"], axis=1)[:, :128].reshape(-1, 16, 8)
    np.testing.assert_array_equal(unpacked, source.images)
    loaded = load_ocr(output, verify_checksum=False)  # the env's loader
    assert_same_words(loaded, source, list(range(12)))
    assert [loaded.word_text(w) for w in range(12)] == [source.word_text(w) for w in range(12)]
    env = HandwritingEnv(data=loaded, folds=sorted(set(loaded.folds.tolist())))
    observation, _ = env.reset(seed=0)
    assert observation.shape == env.observation_space.shape


def test_words_follow_next_id_links_not_line_order(tmp_path: Path) -> None:
    source = synthetic_ocr(n_words=2, seed=5)
    lines = letter_data_lines(source, [0, 1], trailing_tab=False)
    first = source.word_lengths[0]
    # Interleave the two words' lines: a word is its chain of next_id links.
    order = [i for pair in zip(range(first), range(first, len(lines)), strict=False) for i in pair]
    order += [i for i in range(len(lines)) if i not in order]
    path = tmp_path / "letter.data"
    path.write_text("".join(lines[i] for i in order))
    data = read_letter_data(path)
    assert [data.word_text(w) for w in range(2)] == [source.word_text(0), source.word_text(1)]
    np.testing.assert_array_equal(data.images, source.images)


def test_converting_into_a_folder_writes_ocr_letters_npz(tmp_path: Path) -> None:
    source = synthetic_ocr(n_words=3, seed=1)
    path = tmp_path / "letter.data"
    path.write_text("".join(letter_data_lines(source, range(3))))
    written, data = convert_letter_data(path, tmp_path)
    assert written == tmp_path / "ocr_letters.npz" and data.n_words == 3
    assert sorted(p.name for p in tmp_path.iterdir()) == ["letter.data", "ocr_letters.npz"]


@pytest.mark.parametrize(
    ("edit", "message"),
    [
        (lambda f: f[:-1], "line 3: expected 134 tab-separated fields"),
        (lambda f: [f[0], "A", *f[2:]], "line 3: the letter must be one of a-z, got 'A'"),
        (lambda f: [*f[:6], "2", *f[7:]], "line 3: pixel p_0_0 must be 0 or 1, got '2'"),
        (lambda f: [*f[:5], "10", *f[6:]], "line 3: the fold must be 0..9, got 10"),
        (lambda f: [f[0], f[1], "x", *f[3:]], "line 3: the field next_id must be an integer"),
        (lambda f: [f[0], f[1], "999", *f[3:]], "line 3: next_id 999 of character 3"),
        (lambda f: [f[0], f[1], f[2], "7", *f[4:]], "line 3: the character continues the word"),
        (lambda f: ["1", *f[1:]], "line 3: the id 1 was already used on line 1"),
    ],
)
def test_a_malformed_line_is_named(tmp_path: Path, edit, message: str) -> None:
    source = synthetic_ocr(n_words=2, seed=3)
    lines = letter_data_lines(source, [0, 1])
    fields = lines[2].rstrip("\t\n").split("\t")
    lines[2] = "\t".join(edit(fields)) + "\n"
    path = tmp_path / "letter.data"
    path.write_text("".join(lines))
    with pytest.raises(ValueError, match=message):
        read_letter_data(path)


def test_the_cli_refuses_a_malformed_line(tmp_path: Path) -> None:
    source = synthetic_ocr(n_words=2, seed=3)
    lines = letter_data_lines(source, [0, 1])
    lines[4] = lines[4].replace("\t", " ", 3)
    path = tmp_path / "letter.data"
    path.write_text("".join(lines))
    output = tmp_path / "ocr_letters.npz"
    result = run_cli("data", "ocr", str(path), "-o", str(output))
    assert result.returncode == 2 and "Traceback" not in result.stderr, result.stderr
    (line,) = result.stderr.splitlines()
    assert line.startswith("dagger-gym data: error:") and f"{path}, line 5" in line
    assert not output.exists() and not list(tmp_path.glob(".*tmp"))


def test_missing_data_message_says_where_the_data_come_from(monkeypatch, tmp_path: Path) -> None:
    monkeypatch.setenv(ENV_VAR, str(tmp_path / "absent.npz"))
    with pytest.raises(FileNotFoundError) as error:
        HandwritingEnv()
    message = str(error.value)
    for fragment in (
        "Taskar, Guestrin & Koller (2003)",
        "letter.data",
        "id, letter, next_id, word_id, position, fold",
        "p_0_0 .. p_15_7",
        "dagger-gym data ocr letter.data -o ocr_letters.npz",
    ):
        assert fragment in message


def test_fields_are_the_documented_columns() -> None:
    assert LETTER_DATA_FIELDS[:6] == ("id", "letter", "next_id", "word_id", "position", "fold")
    assert LETTER_DATA_FIELDS[6] == "p_0_0" and LETTER_DATA_FIELDS[-1] == "p_15_7"
    assert len(LETTER_DATA_FIELDS) == 6 + 128


@pytest.mark.skipif(not REAL_DATA.is_file(), reason=f"{REAL_DATA} is absent")
def test_round_trip_of_the_real_data(tmp_path: Path) -> None:
    real = load_ocr(REAL_DATA)
    assert content_digest(real) == OCR_CONTENT_SHA256
    words = list(range(int(np.searchsorted(np.cumsum(real.word_lengths), 200))))
    path = tmp_path / "letter.data"
    path.write_text("".join(letter_data_lines(real, words)))
    written, _ = convert_letter_data(path, tmp_path / "part.npz")
    assert_same_words(load_ocr(written, verify_checksum=False), real, words)
    # The reference's arrays in a file of other bytes (as a conversion writes) pass the check.
    copy = save_ocr(real, tmp_path / "copy.npz")
    assert content_digest(load_ocr(copy)) == OCR_CONTENT_SHA256
