"""dagger-gym: interactive imitation learning for Gymnasium, with SB3-style trainers.

Importing the package registers its tasks (``DaggerGym/...``) with Gymnasium;
``gymnasium.make("dagger_gym:DaggerGym/Handwriting-v0")`` imports it on demand.
"""

from __future__ import annotations

import sys
from collections.abc import Sequence
from importlib.abc import MetaPathFinder
from importlib.machinery import ModuleSpec, PathFinder
from importlib.util import spec_from_file_location
from pathlib import Path
from types import ModuleType

_OUTER_PACKAGES = ("trainers", "wrappers", "zoo")
"""The checkout's top-level folders that ``pyproject.toml`` maps to ``dagger_gym.<name>``."""


class _SourceTreeFinder(MetaPathFinder):
    """Finds ``dagger_gym.trainers``, ``.wrappers`` and ``.zoo`` in the checkout's outer folders.

    A wheel holds them inside ``dagger_gym/`` and an editable install maps them with its own
    finder, but Python started in the checkout root imports the bare ``dagger_gym/`` folder
    (the working directory comes first on ``sys.path``), which has no such sub-folders: the
    README's first example would fail right there (docs/architecture.md, "Layout"). Only these three
    names are mapped, so nothing else of the checkout (``tests``, ``benchmarks``) joins the
    namespace; their submodules follow from each package's ``__path__`` as usual.
    """

    def __init__(self, root: Path) -> None:
        self.root = root
        self.folders = {f"{__name__}.{name}": root / name for name in _OUTER_PACKAGES}

    def find_spec(
        self,
        fullname: str,
        path: Sequence[str] | None = None,
        target: ModuleType | None = None,
    ) -> ModuleSpec | None:
        """The spec of one of the three outer packages, or ``None`` for any other name."""
        folder = self.folders.get(fullname)
        if folder is None:
            return None
        return spec_from_file_location(
            fullname, folder / "__init__.py", submodule_search_locations=[str(folder)]
        )


def _checkout_root() -> Path | None:
    """The checkout this package was imported from, or ``None`` for an installed package."""
    package = Path(__file__).parent
    root = package.parent
    if not (root / "pyproject.toml").is_file():
        return None
    for name in _OUTER_PACKAGES:
        # The installed layout (a wheel, --target) has the folders inside the package.
        if (package / name).exists() or not (root / name / "__init__.py").is_file():
            return None
    return root


def _map_outer_packages() -> None:
    root = _checkout_root()
    if root is None:
        return
    if any(type(finder).__name__ == _SourceTreeFinder.__name__ for finder in sys.meta_path):
        return  # importlib.reload of this package: the finder is in place already.
    # Before PathFinder, so that no other install (an editable one of another checkout) can
    # supply sub-packages that do not belong to the dagger_gym imported here.
    index = next((i for i, f in enumerate(sys.meta_path) if f is PathFinder), len(sys.meta_path))
    sys.meta_path.insert(index, _SourceTreeFinder(root))


_map_outer_packages()

from dagger_gym.envs import register_envs  # noqa: E402  (needs the finder above)

__version__ = "0.1.0"

register_envs()

__all__ = ["__version__", "register_envs"]
