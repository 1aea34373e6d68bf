"""The README's code as tests/test_readme.py reads it: its blocks, commands, imports and flags."""

from __future__ import annotations

import ast
import re
import shlex
from dataclasses import dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
README = ROOT / "README.md"

_FENCE = re.compile(r"^```(\w*)[ \t]*\n(.*?)^```[ \t]*$", re.M | re.S)
_INLINE = re.compile(r"`([^`]+)`")
_ASSIGNMENT = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*=")
_RUN_PATH = re.compile(r"(?<![\w/.-])logs/([\w.-]+)/([\w.@-]+)_(\d+)(?![\w-])")
_SEPARATORS = {"&&", "||", ";", "|"}


@dataclass(frozen=True)
class Block:
    """One fenced code block of the README."""

    language: str
    text: str
    line: int

    @property
    def name(self) -> str:
        """``README.md:LINE (LANGUAGE)``, for messages and test ids."""
        return f"README.md:{self.line} ({self.language})"


def readme_text() -> str:
    """The README."""
    return README.read_text(encoding="utf-8")


def blocks(text: str | None = None) -> list[Block]:
    """Every fenced block, with the line of its opening fence."""
    text = readme_text() if text is None else text
    return [
        Block(match.group(1), match.group(2), text.count("\n", 0, match.start()) + 1)
        for match in _FENCE.finditer(text)
    ]


def shell_commands(text: str) -> list[list[str]]:
    """The commands of a shell block: continued lines joined, comments dropped, split at ``&&``.

    Leading ``VAR=value`` assignments of a command are dropped (``SDL_VIDEODRIVER=dummy cmd``),
    but a bare ``export VAR=value`` stays a command.
    """
    joined = re.sub(r"\\\n", " ", text)
    commands: list[list[str]] = []
    for line in joined.splitlines():
        words = shlex.split(line, comments=True)
        current: list[str] = []
        for word in [*words, "&&"]:
            if word in _SEPARATORS:
                while current and _ASSIGNMENT.match(current[0]) and len(current) > 1:
                    current.pop(0)
                if current:
                    commands.append(current)
                current = []
            else:
                current.append(word)
    return commands


def inline_commands(text: str | None = None) -> list[str]:
    """The inline code spans outside the fenced blocks that are ``dagger-gym`` or benchmark runs.

    A span the Markdown source breaks over two lines is joined with one space.
    """
    text = readme_text() if text is None else text
    prose = _FENCE.sub("", text)
    found = []
    for match in _INLINE.finditer(prose):
        span = " ".join(match.group(1).split())
        words = span.split()
        while words and _ASSIGNMENT.match(words[0]):
            words.pop(0)
        benchmark = len(words) > 1 and words[0] == "python" and words[1].startswith("benchmarks/")
        if words and (words[0] == "dagger-gym" or benchmark):
            found.append(span)
    return found


def run_paths(text: str) -> list[tuple[str, str, int]]:
    """The run folders ``logs/<algo>/<stem>_<n>`` a text names: (algo, stem, n)."""
    return [(algo, stem, int(n)) for algo, stem, n in _RUN_PATH.findall(text)]


def imports(source: str) -> list[tuple[str, str | None]]:
    """(module, name) for every import of a Python block (name None for ``import module``)."""
    found: list[tuple[str, str | None]] = []
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.Import):
            found += [(alias.name, None) for alias in node.names]
        elif isinstance(node, ast.ImportFrom) and node.module:
            found += [(node.module, alias.name) for alias in node.names]
    return found


def import_statements(source: str) -> str:
    """Only the import statements of a Python block (to run them cheaply)."""
    tree = ast.parse(source)
    return "\n".join(
        ast.unparse(node) for node in tree.body if isinstance(node, ast.Import | ast.ImportFrom)
    )


def calls(source: str) -> list[tuple[str, list[str]]]:
    """(callee name, keyword names) of every call by a bare name (``DAgger(..., n_envs=4)``)."""
    return [
        (node.func.id, [keyword.arg for keyword in node.keywords if keyword.arg])
        for node in ast.walk(ast.parse(source))
        if isinstance(node, ast.Call) and isinstance(node.func, ast.Name)
    ]


def string_constants(source: str) -> list[str]:
    """Every string literal of a Python block."""
    return [
        node.value
        for node in ast.walk(ast.parse(source))
        if isinstance(node, ast.Constant) and isinstance(node.value, str)
    ]


def script_options(path: Path) -> set[str]:
    """The option strings a script's ``add_argument`` calls declare (plus ``-h``/``--help``)."""
    options = {"-h", "--help"}
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if (
            isinstance(node, ast.Call)
            and isinstance(node.func, ast.Attribute)
            and node.func.attr == "add_argument"
        ):
            options |= {
                arg.value
                for arg in node.args
                if isinstance(arg, ast.Constant)
                and isinstance(arg.value, str)
                and arg.value.startswith("-")
            }
    return options


def letter_data(n_words: int = 12, seed: int = 0) -> str:
    """A small ``letter.data`` (Taskar et al.'s format) of synthetic words, for ``data ocr``."""
    from dagger_gym.envs.handwriting.corpus import synthetic_ocr

    data = synthetic_ocr(n_words=n_words, seed=seed)
    lines, identifier = [], 1
    for word in range(n_words):
        chars = data.word_range(word)
        for position, char in enumerate(chars, start=1):
            next_id = identifier + 1 if position < len(chars) else -1
            letter = chr(ord("a") + int(data.labels[char]))
            pixels = "\t".join(str(int(p)) for p in data.images[char].reshape(-1))
            fold = int(data.folds[word])
            lines.append(
                f"{identifier}\t{letter}\t{next_id}\t{word + 1}\t{position}\t{fold}\t{pixels}\t\n"
            )
            identifier += 1
    return "".join(lines)
