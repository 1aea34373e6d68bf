"""Small torch networks the library builds itself (not SB3's policies)."""

from __future__ import annotations

from torch import nn

__all__ = ["tanh_mlp"]


def tanh_mlp(n_inputs: int, n_outputs: int, hidden: tuple[int, ...]) -> nn.Sequential:
    """Linear layers of the ``hidden`` widths with tanh between them, then a linear output."""
    layers: list[nn.Module] = []
    width = n_inputs
    for size in hidden:
        layers += [nn.Linear(width, size), nn.Tanh()]
        width = size
    layers.append(nn.Linear(width, n_outputs))
    return nn.Sequential(*layers)
