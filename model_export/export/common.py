"""Names shared by the export modules: file names, outputs, variants, exporters."""

from __future__ import annotations

from service.paths import OXFORD_DH3D

DEFAULT_OPSET = 18
MODEL_NAME = "model.onnx"
OUTPUT_NAMES: tuple[str, ...] = ("descriptor", "attention")
WEIGHT_VARIANTS: tuple[str, ...] = ("fp32", "fp16", "int8-fc")
EXPORTERS: tuple[str, ...] = ("torchscript", "dynamo")
OXFORD_DIR = OXFORD_DH3D

# Weights with at least this many elements get the smaller storage; BN vectors etc. stay fp32.
_SMALL_STORAGE_MIN = 4096
