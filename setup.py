"""Package discovery for the one ``dagger_gym`` namespace (the metadata is in pyproject.toml).

``dagger_gym/`` is the namespace itself; the top-level folders ``wrappers/``, ``trainers/`` and
``zoo/`` are installed as ``dagger_gym.wrappers``, ``dagger_gym.trainers`` and
``dagger_gym.zoo``. Every package under the four folders is found here, so that adding a module,
a task family or a trainer sub-package needs no edit to the build files.
"""

from setuptools import find_packages, setup

OUTER_FOLDERS = ("wrappers", "trainers", "zoo")

packages = find_packages(include=["dagger_gym", "dagger_gym.*"])
package_dir = {"dagger_gym": "dagger_gym"}
for folder in OUTER_FOLDERS:
    package_dir[f"dagger_gym.{folder}"] = folder
    packages.append(f"dagger_gym.{folder}")
    packages.extend(f"dagger_gym.{folder}.{name}" for name in find_packages(where=folder))

setup(packages=packages, package_dir=package_dir)
