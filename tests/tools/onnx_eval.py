#!/usr/bin/python3
"""Evaluates an ONNX model with PyTorch's functional ops (Debian has no onnxruntime): the peer
that checks `dodont-export onnx`. Also runs onnx.checker (full check) and shape inference.

    onnx_eval.py MODEL.onnx OUT.npy IN0.npy [IN1.npy ...]    (rows x elements; images NCHW)
"""
import sys

import numpy as np
import onnx
import onnx.numpy_helper
import torch
import torch.nn.functional as F

model = onnx.load(sys.argv[1])
onnx.checker.check_model(model, full_check=True)
onnx.shape_inference.infer_shapes(model, strict_mode=True)
g = model.graph
consts = {t.name: torch.from_numpy(onnx.numpy_helper.to_array(t).copy()) for t in g.initializer}
inputs = [np.load(p) for p in sys.argv[3:]]


def attrs(node):
    return {a.name: onnx.helper.get_attribute_value(a) for a in node.attribute}


def run(row_inputs):
    env = dict(consts)
    for vi, x in zip(g.input, row_inputs):
        shape = [d.dim_value for d in vi.type.tensor_type.shape.dim]
        env[vi.name] = torch.from_numpy(np.asarray(x, np.float32).reshape(shape))
    for n in g.node:
        a, x = attrs(n), [env[i] for i in n.input]
        if n.op_type == "Identity":
            y = x[0]
        elif n.op_type == "Gemm":
            assert a.get("transB", 0) == 1 and a.get("transA", 0) == 0
            y = F.linear(x[0], x[1], x[2] if len(x) > 2 else None)
        elif n.op_type == "Conv":
            p = a.get("pads", [0, 0, 0, 0])
            assert p[0] == p[2] and p[1] == p[3]
            y = F.conv2d(x[0], x[1], x[2] if len(x) > 2 else None, stride=a.get("strides", 1),
                         padding=(p[0], p[1]))
        elif n.op_type == "Flatten":
            y = torch.flatten(x[0], a.get("axis", 1))
        elif n.op_type == "Concat":
            y = torch.cat(x, dim=a["axis"])
        else:
            y = {"Relu": F.relu, "Tanh": torch.tanh, "Sigmoid": torch.sigmoid, "Elu": F.elu}[
                n.op_type](x[0])
        env[n.output[0]] = y
    return env[g.output[0].name].reshape(-1).numpy()


rows = inputs[0].shape[0]
with torch.no_grad():
    out = np.stack([run([inp[r] for inp in inputs]) for r in range(rows)])
np.save(sys.argv[2], out)
