"""A small ONNX-to-torch executor for the MLP policies this project runs.

Why not a converter: onnx2torch's FastSAC module copies a Slice bound to the host (no CUDA-graph capture) and
pulls in torchvision. The policies here use a dozen elementwise/GEMM ops; executing the ONNX graph node by node
with torch ops, all constants resolved at load time, is batched, device-agnostic and graph-capturable.
An op outside the supported set is rejected at load time with its name.
"""
from __future__ import annotations

import onnx
import torch
from onnx import numpy_helper


def _gemm(inputs, attrs):
    a, b = inputs[0], inputs[1]
    if attrs.get("transA", 0):
        a = a.transpose(-1, -2)
    if attrs.get("transB", 0):
        b = b.transpose(-1, -2)
    out = attrs.get("alpha", 1.0) * (a @ b)
    if len(inputs) > 2:
        out = out + attrs.get("beta", 1.0) * inputs[2]
    return out


def _slice(inputs, attrs):
    data, starts, ends = inputs[0], inputs[1].tolist(), inputs[2].tolist()
    axes = inputs[3].tolist() if len(inputs) > 3 else list(range(len(starts)))
    steps = inputs[4].tolist() if len(inputs) > 4 else [1] * len(starts)
    index = [slice(None)] * data.dim()
    for start, end, axis, step in zip(starts, ends, axes, steps):
        index[axis] = slice(start, end, step)
    return data[tuple(index)]


def _reduce_mean(inputs, attrs):
    axes = attrs.get("axes") or (inputs[1].tolist() if len(inputs) > 1 else None)
    keepdims = bool(attrs.get("keepdims", 1))
    if axes is None:
        return inputs[0].mean(keepdim=keepdims)
    return inputs[0].mean(dim=tuple(axes), keepdim=keepdims)


_OPS = {
    "Add": lambda x, a: x[0] + x[1],
    "Sub": lambda x, a: x[0] - x[1],
    "Mul": lambda x, a: x[0] * x[1],
    "Div": lambda x, a: x[0] / x[1],
    "Pow": lambda x, a: torch.pow(x[0], x[1]),
    "Sqrt": lambda x, a: torch.sqrt(x[0]),
    "Tanh": lambda x, a: torch.tanh(x[0]),
    "Sigmoid": lambda x, a: torch.sigmoid(x[0]),
    "Relu": lambda x, a: torch.relu(x[0]),
    "Elu": lambda x, a: torch.nn.functional.elu(x[0], alpha=a.get("alpha", 1.0)),
    "Gemm": _gemm,
    "MatMul": lambda x, a: x[0] @ x[1],
    "Concat": lambda x, a: torch.cat(x, dim=a["axis"]),
    "Slice": _slice,
    "ReduceMean": _reduce_mean,
    "Identity": lambda x, a: x[0],
}
# Ops whose inputs past the first are shape-like and must stay on the host as Python values.
_HOST_ARGS = {"Slice", "ReduceMean"}


class OnnxModule(torch.nn.Module):
    """Runs a single-input, single-output ONNX graph with torch; any leading batch size works."""

    def __init__(self, model: onnx.ModelProto):
        super().__init__()
        graph = model.graph
        unknown = sorted({n.op_type for n in graph.node} - set(_OPS) - {"Constant"})
        if unknown:
            raise ValueError(f"ONNX graph uses unsupported ops {unknown}; supported: {sorted(_OPS)}")
        init_names = {i.name for i in graph.initializer}
        inputs = [i for i in graph.input if i.name not in init_names]
        if len(inputs) != 1 or len(graph.output) != 1:
            raise ValueError("expected an ONNX graph with exactly one input and one output")
        self.input_name = inputs[0].name
        self.output_name = graph.output[0].name
        self._constants: dict[str, torch.Tensor] = {}
        self._host_constants: dict[str, torch.Tensor] = {}
        for init in graph.initializer:
            self._add_constant(init.name, torch.from_numpy(numpy_helper.to_array(init).copy()))
        self._nodes = []
        for node in graph.node:
            attrs = {a.name: onnx.helper.get_attribute_value(a) for a in node.attribute}
            if node.op_type == "Constant":
                self._add_constant(node.output[0], torch.from_numpy(numpy_helper.to_array(attrs["value"]).copy()))
                continue
            self._nodes.append((node.op_type, list(node.input), node.output[0], attrs))

    def _add_constant(self, name: str, value: torch.Tensor) -> None:
        self._host_constants[name] = value
        buffer_name = f"c{len(self._constants)}"
        self.register_buffer(buffer_name, value.float() if value.is_floating_point() else value, persistent=False)
        self._constants[name] = buffer_name

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        values: dict[str, torch.Tensor] = {self.input_name: x}
        for op, names, out, attrs in self._nodes:
            args = []
            for i, name in enumerate(names):
                if name in values:
                    args.append(values[name])
                elif op in _HOST_ARGS and i > 0:
                    args.append(self._host_constants[name])
                else:
                    args.append(getattr(self, self._constants[name]))
            values[out] = _OPS[op](args, attrs)
        return values[self.output_name]
