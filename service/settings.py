"""One settings tree for the service (pydantic-settings, env prefix ``PCAN_``, ``__`` for nesting).

Example: ``PCAN_MODEL__THREADS=2``, ``PCAN_INDEX__KIND=hnsw``, ``PCAN_AUTH__WRITE_KEYS='["k1"]'``.
Stage classes take plain arguments; small factories turn these sections into them.
"""

from __future__ import annotations

from pathlib import Path
from typing import Literal

from pydantic import BaseModel, Field, SecretStr
from pydantic_settings import BaseSettings, SettingsConfigDict

REPO_ROOT = Path(__file__).resolve().parents[1]
DEMO_MODEL = Path(__file__).resolve().parent / "model" / "demo" / "model.onnx"


class ModelSettings(BaseModel):
    path: Path = Field(DEMO_MODEL, description="ONNX model; manifest.json must sit beside it.")
    threads: int = Field(
        1,
        ge=1,
        le=256,
        description="ONNX Runtime intra-op threads per request (explicit; see api.worker_threads).",
    )
    max_batch: int = Field(8, ge=1, le=256, description="Largest batch sent to the model.")


class PreprocessSettings(BaseModel):
    crop_radius_m: float | None = Field(25.0, gt=0, description="XY crop radius around the sensor.")
    ground: Literal["ransac", "none"] = "ransac"
    ground_threshold_m: float = Field(0.5, gt=0)
    min_points: int = Field(1024, ge=16, description="Fewest usable points after crop/ground.")
    seed: int = Field(0, description="Seed of the random fill (deterministic answers).")


class IndexSettings(BaseModel):
    data_dir: Path = Field(Path("data/service"), description="SQLite catalog + faiss checkpoint.")
    kind: Literal["flat", "hnsw"] = "flat"
    hnsw_m: int = Field(32, ge=4, le=128)
    ef_search: int = Field(128, ge=1)
    threads: int = Field(1, ge=1, le=256, description="faiss OpenMP threads (explicit).")
    checkpoint_every: int = Field(1000, ge=1, description="Changes between index checkpoints.")
    store_clouds: bool = Field(True, description="Keep prepared clouds so `pcan reindex` works.")


class ApiSettings(BaseModel):
    host: str = "127.0.0.1"
    port: int = Field(8000, ge=1, le=65535)
    max_body_bytes: int = Field(32 * 1024 * 1024, ge=1024, description="Enforced while reading.")
    max_points: int = Field(2_000_000, ge=4096)
    max_top_k: int = Field(100, ge=1)
    request_timeout_s: float = Field(30.0, gt=0)
    # bench.serving on 2 cores: 1 ORT thread x 2 workers gives the most queries/s (17.1 at 8
    # clients vs 13.7 for 2 x 8); a lone client is faster with 2 ORT threads (77 vs 114 ms).
    worker_threads: int = Field(
        2, ge=1, le=256, description="Concurrent CPU-bound requests (about one per core)."
    )


class AuthSettings(BaseModel):
    write_keys: list[SecretStr] = Field(
        default_factory=list, description="Keys allowed to change the map (and to query)."
    )
    read_keys: list[SecretStr] = Field(
        default_factory=list, description="Keys allowed to query. Empty: queries need no key."
    )


class Settings(BaseSettings):
    model_config = SettingsConfigDict(
        env_prefix="PCAN_", env_nested_delimiter="__", env_file=".env", extra="ignore"
    )

    model: ModelSettings = ModelSettings()
    preprocess: PreprocessSettings = PreprocessSettings()
    index: IndexSettings = IndexSettings()
    api: ApiSettings = ApiSettings()
    auth: AuthSettings = AuthSettings()
    log_level: str = "INFO"

    def public_dict(self) -> dict:
        """Settings without secrets (for /v1/info and start-up logs)."""
        data = self.model_dump(mode="json")
        data["auth"] = {
            "write_keys": len(self.auth.write_keys),
            "read_keys": len(self.auth.read_keys),
        }
        return data
