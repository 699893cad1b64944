"""The activations a model's hidden layers may use: one row each, with every form bco needs
(the numpy function models run with, the torch module they train with, the ONNX operator they
export to). A new activation is one row here."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

LEAKY_SLOPE = 0.01
"""The leaky ReLU's slope below zero (torch's default)."""


def _leaky_relu(x: np.ndarray) -> np.ndarray:
    # max(x, 0.01 x) equals the leaky ReLU for a slope below 1, in two array operations, not three
    return np.maximum(x, LEAKY_SLOPE * x)


def _relu(x: np.ndarray) -> np.ndarray:
    return np.maximum(x, 0)


@dataclass(frozen=True)
class ActivationKind:
    """One activation in each of its forms."""

    numpy: Callable[[np.ndarray], np.ndarray]
    """The function models run with (named, not a lambda: models travel to worker processes)."""
    torch_module: str
    """Its module in `torch.nn`, by name (the core runs without torch)."""
    onnx_op: str
    """Its ONNX operator."""
    onnx_attributes: dict[str, Any] = field(default_factory=dict)


ACTIVATIONS: dict[str, ActivationKind] = {
    "leaky_relu": ActivationKind(_leaky_relu, "LeakyReLU", "LeakyRelu", {"alpha": LEAKY_SLOPE}),
    "relu": ActivationKind(_relu, "ReLU", "Relu"),
    "tanh": ActivationKind(np.tanh, "Tanh", "Tanh"),
}


def torch_module(name: str) -> Any:
    """The `torch.nn` module class of an activation."""
    from torch import nn

    return getattr(nn, ACTIVATIONS[name].torch_module)


def named(torch_class: type) -> str | None:
    """The activation whose torch module this is, or None."""
    return next((n for n, a in ACTIVATIONS.items() if a.torch_module == torch_class.__name__), None)
