"""Reaching Ray: importing it (the ``[ray]`` extra), attaching to a cluster, counting its CPUs.

Where :func:`connect` attaches:

- ``address=None`` (and no ``RAY_ADDRESS``): the cluster ``ray start --head`` recorded in Ray's
  current-cluster file (``$RAY_TMPDIR/ray/ray_current_cluster``, by default
  ``/tmp/ray/ray_current_cluster``) if its head still answers, else a new Ray on this machine
  alone. A recorded head that no longer answers (its processes were killed, or the machine
  rebooted, without ``ray stop``) is named in a warning, not an error: the user asked for no
  cluster in particular.
- ``"auto"``: that recorded cluster, which must answer (with none recorded, Ray looks for a
  Ray running on this machine).
- ``"host:port"``: that cluster; nothing answering there fails at once (Ray would retry for
  minutes) with :class:`RayUnreachable`.
"""

from __future__ import annotations

import os
import socket
import sys
import warnings
from pathlib import Path
from typing import Any

__all__ = [
    "RayCollectorError",
    "RayUnreachable",
    "connect",
    "cpu_arithmetic",
    "cpu_counts",
    "current_cluster_file",
    "import_ray",
    "local_too_small",
    "started_here",
]

_STARTED_HERE: set[str] = set()
"""The GCS addresses of the Ray instances :func:`connect` started on this machine."""

_FIX = (
    "start one with `ray start --head` (and `ray start --address HEAD_IP:6379` on the other "
    "machines), or pass ray_address=None for a Ray on this machine alone."
)


class RayCollectorError(RuntimeError):
    """Collection on Ray cannot go on; the message says why and what to do."""


class RayUnreachable(ConnectionError, RayCollectorError):
    """No Ray cluster answers where one was asked for (one line: where, and the fix)."""


def import_ray() -> Any:
    """Import Ray, or say which extra installs it."""
    try:
        import ray
    except ImportError as error:  # pragma: no cover - the [test] extra installs Ray
        raise ImportError(
            'collector="ray" needs Ray: pip install "dagger-gym[ray]" (or pip install "ray>=2.9").'
        ) from error
    return ray


def current_cluster_file() -> Path:
    """Ray's current-cluster file: where ``ray start --head`` records the head's address."""
    try:
        from ray._common.utils import get_ray_address_file

        return Path(get_ray_address_file(None))
    except (ImportError, AttributeError):  # pragma: no cover - Ray's layout before 2.40
        if "RAY_TMPDIR" in os.environ:
            root = os.environ["RAY_TMPDIR"]
        elif sys.platform.startswith("linux") and "TMPDIR" in os.environ:
            root = os.environ["TMPDIR"]
        else:
            root = "/tmp"
        return Path(root, "ray", "ray_current_cluster")


def _refused(address: str) -> str | None:
    """Why a TCP connection to ``host:port`` fails within 5 s, or None if something answers."""
    host, _, port = address.rpartition(":")
    try:
        socket.create_connection((host or "127.0.0.1", int(port)), timeout=5.0).close()
    except ValueError:
        return "not a host:port address"
    except OSError as error:
        return error.strerror or type(error).__name__
    return None


def _recorded_head(address: str | None) -> str | None:
    """Where ``address`` (None or ``"auto"``) attaches: the live recorded head, else ``address``.

    A recorded head that does not answer fails ``"auto"`` and is warned about for None.
    """
    path = current_cluster_file()
    try:
        recorded = path.read_text(encoding="utf-8").strip()
    except OSError:
        recorded = ""
    if not recorded:
        return address  # "auto": Ray looks for a Ray running here; None: a new local one
    why = _refused(recorded)
    if why is None:
        return recorded
    if address == "auto":
        raise RayUnreachable(
            f"ray_address='auto' names the Ray head recorded in {path}, {recorded}, and nothing "
            f"answers there ({why}; `ray start --head` stopped without `ray stop`?): start it "
            "again, run `ray stop` to forget it, or pass ray_address=None for a Ray on this "
            "machine alone."
        )
    warnings.warn(
        f"{path} names a Ray head at {recorded} where nothing answers ({why}; a `ray start "
        "--head` stopped without `ray stop`, or a reboot): starting a Ray on this machine "
        "alone instead (`ray stop` removes the stale file).",
        stacklevel=4,
    )
    return None


def connect(ray: Any, address: str | None) -> bool:
    """``ray.init`` at ``address`` (see the module), saying what to do when nothing answers.

    Returns:
        Whether a new Ray was started on this machine alone (no autoscaler will add CPUs).

    Raises:
        RayUnreachable: If no cluster answers at the address asked for (``address``,
            ``RAY_ADDRESS``, or for ``"auto"`` the current-cluster file).
    """
    given = "ray_address"
    if address in (None, "auto") and os.environ.get("RAY_ADDRESS"):
        address, given = os.environ["RAY_ADDRESS"], "RAY_ADDRESS"
    if address in (None, "auto"):
        resolved = _recorded_head(address)
        if resolved not in (None, "auto"):
            given = f"the head recorded in {current_cluster_file()}"
        address = resolved or "local"  # None: nothing recorded answers
    elif address != "local" and not address.startswith("ray://"):
        why = _refused(address)
        if why is not None:
            raise RayUnreachable(
                f"No Ray cluster answers at {given}={address!r} (nothing listens there: "
                f"{why}): {_FIX}"
            )
    try:
        ray.init(address=address, include_dashboard=False, log_to_driver=False)
    except ConnectionError as error:
        message = " ".join(str(error).split())
        raise RayUnreachable(
            f"Cannot attach to the Ray cluster at {address!r} ({given}; {message}): {_FIX}"
        ) from None
    if address != "local":
        return False
    _STARTED_HERE.add(str(ray.get_runtime_context().gcs_address))
    return True


def started_here(ray: Any) -> bool:
    """Whether the Ray this process is attached to was started by it, on this machine alone."""
    try:
        if str(ray.get_runtime_context().gcs_address) in _STARTED_HERE:
            return True
    except Exception:  # a Ray Client connection (ray://) has no GCS address here
        return False
    node = getattr(getattr(ray, "_private", None), "worker", None)
    node = getattr(node, "_global_node", None)
    is_head = getattr(node, "is_head", None)
    return bool(is_head()) if callable(is_head) else False


def cpu_counts(ray: Any) -> tuple[float, float]:
    """The cluster's CPUs and, of them, those no actor or task holds now."""
    total = float(ray.cluster_resources().get("CPU", 0.0))
    free = float(ray.available_resources().get("CPU", 0.0))
    return total, min(free, total)


def cpu_arithmetic(ray: Any, num_workers: int, num_cpus: float) -> tuple[str, bool, bool]:
    """What the workers need against what the cluster has.

    Returns:
        The sentence, whether the cluster has fewer CPUs than the workers need, and whether
        fewer of them are free now.
    """
    needed = num_workers * num_cpus
    total, free = cpu_counts(ray)
    text = (
        f"{num_workers} workers of num_cpus={num_cpus:g} need {needed:g} CPUs and the Ray "
        f"cluster has {total:g} ({free:g} free)"
    )
    return text, needed > total, needed > free


def local_too_small(ray: Any, num_workers: int, num_cpus: float) -> str:
    """Why workers cannot start on the Ray this process started alone, and the fixes."""
    total, _ = cpu_counts(ray)
    fits = int(total // num_cpus) if num_cpus > 0 else 0
    share = int(total / num_workers * 100) / 100
    fixes = [f"num_workers={fits} (--num-workers {fits})"] if fits >= 1 else []
    if share > 0:
        fixes.append(f"collector_kwargs={{'num_cpus': {share:g}}} (workers share CPUs)")
    fixes.append("the address of a bigger cluster (ray_address=..., --ray-address ...)")
    return (
        f"{num_workers} workers of num_cpus={num_cpus:g} need {num_workers * num_cpus:g} CPUs "
        f"and the Ray this process started on this machine alone (no ray_address) has "
        f"{total:g}; no autoscaler adds CPUs to it, so they would never all start: pass "
        f"{', or '.join(fixes)}."
    )
