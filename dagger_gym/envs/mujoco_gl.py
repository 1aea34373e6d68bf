"""MuJoCo's OpenGL backend, chosen before MuJoCo is imported, and the check for a window.

MuJoCo reads ``MUJOCO_GL`` once, when it is imported; unset, it renders through GLFW, which needs
a display. On a Linux machine without one (neither ``DISPLAY`` nor ``WAYLAND_DISPLAY`` set) an
``rgb_array`` frame then fails ("an OpenGL platform library has not been loaded"), and a window
(``render_mode="human"``) aborts the whole process inside GLFW (``glfwGetVideoMode: Assertion
'monitor != NULL'``), which no ``try`` can catch. So the dagger-gym MuJoCo envs
(:mod:`dagger_gym.envs.fetch.env`, :mod:`dagger_gym.envs.quadrotor.sim`) call
:func:`choose_mujoco_gl` before their ``import mujoco``: on a headless Linux machine with
``MUJOCO_GL`` unset it sets ``MUJOCO_GL=egl`` if an EGL context can be made (checked once, in a
child process, about 0.3 s), else ``osmesa``. Child processes inherit the choice. A ``MUJOCO_GL``
the user set is never changed, and nothing is changed where there is a display. Where MuJoCo was
imported before (``import mujoco`` ahead of the env), the choice comes too late and is not made.

:func:`check_window` turns ``render_mode="human"`` without a display into a one-line Python
error at the env's construction, and :func:`offscreen_hint` says what to set when an offscreen
frame fails because MuJoCo was imported with GLFW on a headless machine.
"""

from __future__ import annotations

import os
import subprocess
import sys
from collections.abc import Callable, Mapping, MutableMapping

__all__ = [
    "NO_DISPLAY",
    "check_window",
    "choose_mujoco_gl",
    "egl_works",
    "has_display",
    "offscreen_hint",
]

NO_DISPLAY = (
    'render_mode="human" needs a display, and there is none (DISPLAY and WAYLAND_DISPLAY are '
    'unset): use render_mode="rgb_array" for frames, or run under a virtual display '
    "(xvfb-run python ...)."
)
"""The error of a window asked for on a headless machine."""

_EGL_PROBE = (
    "import os\n"
    "os.environ['MUJOCO_GL'] = 'egl'\n"
    "from mujoco.egl import GLContext\n"
    "context = GLContext(8, 8)\n"
    "context.make_current()\n"
    "context.free()\n"
    "print('egl works')\n"
)
"""What MuJoCo does to render with EGL: make a context and make it current."""


def _is_linux(platform: str | None) -> bool:
    return (sys.platform if platform is None else platform).startswith("linux")


def has_display(environ: Mapping[str, str] | None = None) -> bool:
    """Whether a window can open: ``DISPLAY`` (X11) or ``WAYLAND_DISPLAY`` is set."""
    environ = os.environ if environ is None else environ
    return bool(environ.get("DISPLAY") or environ.get("WAYLAND_DISPLAY"))


def egl_works(timeout: float = 60.0) -> bool:
    """Whether MuJoCo can make an EGL context here, tried in a child process.

    A child process, so that a broken driver cannot crash the caller, and so that this process
    has not imported MuJoCo yet when ``MUJOCO_GL`` is set.

    Args:
        timeout: Seconds before the attempt counts as a failure.
    """
    environment = {**os.environ, "MUJOCO_GL": "egl"}
    try:
        result = subprocess.run(
            [sys.executable, "-c", _EGL_PROBE],
            env=environment,
            capture_output=True,
            text=True,
            timeout=timeout,
            check=False,
        )
    except (OSError, subprocess.SubprocessError):
        return False
    return result.returncode == 0 and "egl works" in result.stdout


def choose_mujoco_gl(
    environ: MutableMapping[str, str] | None = None,
    *,
    platform: str | None = None,
    modules: Mapping[str, object] | None = None,
    egl_probe: Callable[[], bool] = egl_works,
) -> str | None:
    """Set ``MUJOCO_GL`` on a headless Linux machine before MuJoCo is imported.

    Args:
        environ: The environment to read and set (``os.environ``).
        platform: ``sys.platform``'s value (for tests).
        modules: The imported modules (``sys.modules``): once ``mujoco`` is in them, its
            backend is fixed and nothing is set.
        egl_probe: Whether EGL works (:func:`egl_works`).

    Returns:
        The backend set (``"egl"`` or ``"osmesa"``), or None where nothing was set (another
        system, a display, ``MUJOCO_GL`` already set, or MuJoCo already imported).
    """
    environ = os.environ if environ is None else environ
    modules = sys.modules if modules is None else modules
    if not _is_linux(platform) or environ.get("MUJOCO_GL") or has_display(environ):
        return None
    if "mujoco" in modules:
        return None
    platform_library = environ.get("PYOPENGL_PLATFORM", "").lower()
    if platform_library in ("egl", "osmesa"):
        backend = platform_library  # PyOpenGL is told already; MuJoCo must agree with it
    else:
        backend = "egl" if egl_probe() else "osmesa"
    environ["MUJOCO_GL"] = backend
    return backend


def check_window(
    render_mode: str | None,
    environ: Mapping[str, str] | None = None,
    *,
    platform: str | None = None,
) -> None:
    """Refuse ``render_mode="human"`` on a Linux machine without a display.

    Raises:
        RuntimeError: :data:`NO_DISPLAY`, rather than GLFW's abort at the first frame.
    """
    if render_mode == "human" and _is_linux(platform) and not has_display(environ):
        raise RuntimeError(NO_DISPLAY)


def offscreen_hint(
    environ: Mapping[str, str] | None = None, *, platform: str | None = None
) -> str | None:
    """What to set when MuJoCo, imported with GLFW on a headless Linux machine, cannot render.

    Returns:
        The message, or None where the failure has another cause (a display, or an offscreen
        backend chosen).
    """
    environ = os.environ if environ is None else environ
    backend = environ.get("MUJOCO_GL", "").lower()
    if not _is_linux(platform) or has_display(environ) or backend in ("egl", "osmesa"):
        return None
    return (
        f"MuJoCo cannot render here: it was imported with MUJOCO_GL={backend or 'unset'} (GLFW) "
        "and there is no display; set MUJOCO_GL=egl (or osmesa) before mujoco is imported, "
        "e.g. MUJOCO_GL=egl python ..."
    )
