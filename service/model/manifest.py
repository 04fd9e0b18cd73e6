"""The model manifest (``manifest.json`` beside ``model.onnx``): identity and contract."""

from __future__ import annotations

import hashlib
import json
from pathlib import Path
from typing import Any

from pydantic import BaseModel, Field, ValidationError

from service.errors import ManifestError

MANIFEST_NAME = "manifest.json"


class TensorSpec(BaseModel):
    name: str
    dtype: str  # numpy dtype name: "float32", "int64"
    shape: list[int | str]  # symbolic dims as strings, e.g. ["batch", 4096, 3]


class Manifest(BaseModel):
    format_version: int = 1
    variant: str
    inputs: list[TensorSpec]
    outputs: list[TensorSpec]
    descriptor_dim: int
    num_points: int = 4096
    opset: int
    sha256: str
    preprocess: dict[str, Any] = Field(default_factory=dict)
    grouping: dict[str, Any] = Field(default_factory=dict)
    network: dict[str, Any] = Field(default_factory=dict)
    training: dict[str, Any] = Field(default_factory=dict)
    evaluation: dict[str, Any] = Field(default_factory=dict)
    parity: dict[str, Any] = Field(default_factory=dict)
    variants: dict[str, Any] = Field(default_factory=dict)  # fp16/int8 siblings and their figures
    created: str = ""

    def save(self, path: Path) -> None:
        """Write as indented JSON."""
        Path(path).write_text(self.model_dump_json(indent=2) + "\n")


def sha256_file(path: str | Path) -> str:
    """Hex sha256 of a file, streamed."""
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        for chunk in iter(lambda: fh.read(1 << 20), b""):
            h.update(chunk)
    return h.hexdigest()


def manifest_path_for(model_path: str | Path) -> Path:
    """``manifest.json`` in the model's folder."""
    return Path(model_path).with_name(MANIFEST_NAME)


def load_manifest(model_path: str | Path, *, check_sha: bool = True) -> Manifest:
    """Read and validate the manifest beside ``model_path``; the sha must match the file."""
    mpath = manifest_path_for(model_path)
    if not mpath.is_file():
        raise ManifestError(f"no {MANIFEST_NAME} beside {model_path}")
    try:
        manifest = Manifest.model_validate(json.loads(mpath.read_text()))
    except (ValidationError, json.JSONDecodeError) as exc:
        raise ManifestError(f"{mpath}: invalid manifest: {exc}") from exc
    if check_sha:
        actual = sha256_file(model_path)
        if actual != manifest.sha256:
            raise ManifestError(
                f"{model_path}: sha256 {actual[:12]} does not match the manifest's "
                f"{manifest.sha256[:12]}; re-export the model or fix the manifest"
            )
    return manifest
