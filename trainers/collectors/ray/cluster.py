"""Reaching Ray: importing it (the ``[ray]`` extra) and attaching to a cluster."""

from __future__ import annotations

import socket
from typing import Any

__all__ = ["connect", "import_ray"]


def import_ray() -> Any:
    """Import Ray, or say which extra installs it."""
    try:
        import ray
    except ImportError as error:  # pragma: no cover - the [test] extra installs Ray
        raise ImportError(
            'collector="ray" needs Ray: pip install "dagger-gym[ray]" (or pip install "ray>=2.9").'
        ) from error
    return ray


def connect(ray: Any, address: str | None) -> None:
    """``ray.init(address)``, with a message that says what to do when nothing answers there.

    Ray retries an address where no cluster runs for minutes; a ``host:port`` that refuses a
    TCP connection within 5 s is reported at once instead.
    """
    fix = (
        "start one with `ray start --head` (and `ray start --address HEAD_IP:6379` on the "
        "other machines), or pass ray_address=None for a Ray on this machine alone."
    )
    if address not in (None, "auto", "local") and not address.startswith("ray://"):
        host, _, port = address.rpartition(":")
        try:
            socket.create_connection((host or "127.0.0.1", int(port)), timeout=5.0).close()
        except (OSError, ValueError) as error:
            raise ConnectionError(
                f"No Ray cluster answers at ray_address={address!r} ({error}): {fix}"
            ) from None
    try:
        ray.init(address=address, include_dashboard=False, log_to_driver=False)
    except ConnectionError as error:
        raise ConnectionError(f"Cannot attach to a Ray cluster ({error}): {fix}") from None
