"""Policies out: a bco policy (or expert) as an ONNX graph, for a robot stack or a C++ controller.

The graph holds the whole forward pass bco acts with: the input features the model reads, its
input normalisation (and an expert's clip), every ensemble member's layers, the members' mean,
and the action: argmax for discrete actions, the mean clipped to the action bounds for
continuous ones. Input `state` (float32, [batch, obs_dim]); outputs `action` (int64 [batch],
or float32 [batch, act_dim]) and, for discrete actions, `probabilities` (float32 [batch, n]).

Written node by node with onnx's helper from the model's own arrays, not traced through
torch.onnx: bco acts with a numpy forward pass, so there is no torch module to trace, and the
graph is then exactly the arithmetic bco runs, in the same order, with reproducible bytes.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from bco import __version__
from bco.activations import ACTIVATIONS
from bco.errors import BcoError
from bco.io.files import atomic_path, file_sha256
from bco.models import INPUT_STATE, ROLES_THAT_ACT, Model

INPUT = "state"
ACTION = "action"
PROBABILITIES = "probabilities"
OPSET = 17


def _onnx() -> Any:
    try:
        import onnx
    except ImportError:
        raise BcoError(
            "exporting to ONNX needs the onnx package: pip install 'bco[onnx]'"
        ) from None
    return onnx


class _Graph:
    """Nodes and constants, each given a unique name."""

    def __init__(self, onnx: Any) -> None:
        self.onnx, self.nodes, self.constants, self.count = onnx, [], [], 0

    def name(self, stem: str) -> str:
        self.count += 1
        return f"{stem}_{self.count}"

    def constant(self, stem: str, values: np.ndarray) -> str:
        name = self.name(stem)
        self.constants.append(self.onnx.numpy_helper.from_array(np.ascontiguousarray(values), name))
        return name

    def op(self, kind: str, inputs: list[str], output: str | None = None, **attrs: Any) -> str:
        out = output or self.name(kind.lower())
        self.nodes.append(self.onnx.helper.make_node(kind, inputs, [out], **attrs))
        return out


def policy_graph(model: Model, source_sha256: str = "") -> Any:
    """The ONNX model of a policy's acting (see the module's docstring)."""
    onnx = _onnx()
    if model.role not in ROLES_THAT_ACT or model.input_kind != INPUT_STATE:
        raise BcoError(f"only a policy or an expert can be exported to ONNX, not a {model.role}")
    g = _Graph(onnx)
    space = model.action_space
    x = INPUT
    if model.input_indices != tuple(range(model.env.obs_dim)):
        indices = np.asarray(model.input_indices, dtype=np.int64)
        x = g.op("Gather", [x, g.constant("indices", indices)], axis=1)
    x = g.op("Sub", [x, g.constant("input_mean", model.input_mean.astype(np.float32))])
    x = g.op("Div", [x, g.constant("input_std", model.input_std.astype(np.float32))])
    if model.input_clip is not None:
        bound = np.float32(model.input_clip)
        x = g.op("Clip", [x, g.constant("clip_low", -bound), g.constant("clip_high", bound)])
    outputs = [_member(g, model, m, x) for m in model.members()]
    value_info = []
    if space.is_discrete:
        if len(outputs) == 1:  # bco acts by the argmax of the logits
            g.op("Softmax", outputs, PROBABILITIES, axis=-1)
            g.op("ArgMax", outputs, ACTION, axis=1, keepdims=0)
        else:  # an ensemble by the argmax of its members' mean probabilities
            probs = [g.op("Softmax", [o], axis=-1) for o in outputs]
            g.op("ArgMax", [_mean(g, probs, PROBABILITIES)], ACTION, axis=1, keepdims=0)
        value_info.append(_tensor(onnx, ACTION, onnx.TensorProto.INT64, ["batch"]))
        value_info.append(_tensor(onnx, PROBABILITIES, onnx.TensorProto.FLOAT, ["batch", space.n]))
    else:
        mean = _mean(g, outputs, None)
        low = g.constant("action_low", np.asarray(space.low, dtype=np.float32))
        high = g.constant("action_high", np.asarray(space.high, dtype=np.float32))
        g.op("Min", [g.op("Max", [mean, low]), high], ACTION)
        value_info.append(_tensor(onnx, ACTION, onnx.TensorProto.FLOAT, ["batch", space.dim]))
    graph = onnx.helper.make_graph(
        g.nodes,
        f"bco_{model.role}",
        [_tensor(onnx, INPUT, onnx.TensorProto.FLOAT, ["batch", model.env.obs_dim])],
        value_info,
        initializer=g.constants,
    )
    proto = onnx.helper.make_model(
        graph,
        opset_imports=[onnx.helper.make_opsetid("", OPSET)],
        producer_name="bco",
        producer_version=__version__,
        doc_string=f"bco {model.role} for {model.env.env_id}: {model.architecture.describe()}",
    )
    proto.ir_version = 8  # readable by every onnxruntime since 1.14
    meta = {
        "env_id": model.env.env_id,
        "env": str(model.env.to_dict()),
        "action_kind": space.kind,
        "input": INPUT,
        "output": ACTION,
        "source_sha256": source_sha256,
    }
    onnx.helper.set_model_props(proto, meta)
    onnx.checker.check_model(proto)
    return proto


def _member(g: _Graph, model: Model, member: Model, x: str) -> str:
    """One member's layers: Gemm (x W^T + b) with the activation between them; the action
    part of its output (an input-dependent std head's log stds are left out)."""
    last = len(member.layers) - 1
    for i, (weight, bias) in enumerate(member.layers):
        w = g.constant("weight", weight.astype(np.float32))
        b = g.constant("bias", bias.astype(np.float32))
        x = g.op("Gemm", [x, w, b], transB=1)
        if i < last:
            x = _activation(g, model.architecture.activation, x)
    if model.std_from_input:
        starts, ends = np.array([0], np.int64), np.array([model.action_space.dim], np.int64)
        axes = np.array([1], np.int64)
        x = g.op(
            "Slice",
            [x, g.constant("start", starts), g.constant("end", ends), g.constant("axes", axes)],
        )
    return x


def _activation(g: _Graph, name: str, x: str) -> str:
    kind = ACTIVATIONS.get(name)
    if kind is None:
        raise BcoError(f"activation {name!r} has no ONNX export")
    return g.op(kind.onnx_op, [x], **kind.onnx_attributes)


def _mean(g: _Graph, values: list[str], output: str | None) -> str:
    if len(values) == 1:
        return values[0]
    total = g.op("Sum", values)
    return g.op("Div", [total, g.constant("members", np.float32(len(values)))], output)


def _tensor(onnx: Any, name: str, kind: int, shape: list[Any]) -> Any:
    return onnx.helper.make_tensor_value_info(name, kind, shape)


def write_onnx(path: Path | str, model: Model, source: Path) -> None:
    """The policy at `source` as an ONNX file, written atomically."""
    proto = policy_graph(model, file_sha256(source))
    with atomic_path(path) as tmp:
        tmp.write_bytes(proto.SerializeToString())
