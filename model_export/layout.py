"""The PointNetVLAD benchmark layout on disk, shared by the synthetic generator and the readers.

```
<root>/<dataset>/dataset.json                              # DatasetInfo (below)
<root>/<dataset>/<run>/pointcloud_20m/<timestamp>.bin      # float64 (4096, 3), normalised
<root>/<dataset>/<run>/pointcloud_20m/<timestamp>.labels.npy   # uint8 (4096,), optional
<root>/<dataset>/<run>/pointcloud_locations_20m.csv        # timestamp,northing,easting
<root>/<dataset>/<run>/pointcloud_20m_10overlap/<timestamp>.bin       # training, ~10 m apart
<root>/<dataset>/<run>/pointcloud_locations_20m_10overlap.csv
```

Evaluation uses ``pointcloud_20m`` (disjoint ~20 m submaps) of the evaluation runs: the database is
every submap of a run, the queries are the submaps inside the square test regions. Training uses
``pointcloud_20m_10overlap`` outside the test regions. Positions are the *recorded* ones (GPS-like
noise included), exactly as a real benchmark's CSVs. The file names and the reader
(``read_run``) are the service's, ``service/layout.py``; this module adds the dataset description
and the protocol constants of the training side.
"""

from __future__ import annotations

import json
from dataclasses import asdict, dataclass, field
from pathlib import Path

# The file layout is the service's (service/layout.py, its one reader); re-exported here.
from service.layout import (  # noqa: F401
    CSV_HEADER,
    DATASET_JSON,
    EVAL_CSV,
    EVAL_FOLDER,
    LABELS_SUFFIX,
    TRAIN_CSV,
    TRAIN_FOLDER,
    TRUE_EVAL_CSV,
    TRUE_TRAIN_CSV,
)

# Per-point semantic classes of the synthetic benchmark (uint8 ids in the .labels.npy sidecars).
CLASS_NAMES: tuple[str, ...] = (
    "ground",
    "building",
    "pole_sign",
    "vegetation",
    "vehicle",
    "pedestrian",
    "other",
)

# PointNetVLAD protocol constants (PCAN.md).
TRUE_NEIGHBOUR_M = 25.0
TRAIN_POSITIVE_M = 10.0
TRAIN_NEGATIVE_M = 50.0
TEST_REGION_HALF_WIDTH_M = 150.0  # Oxford; a synthetic dataset may record a smaller one


@dataclass
class DatasetInfo:
    """Contents of ``dataset.json``."""

    name: str
    runs: list[str]
    test_regions: list[tuple[float, float]]  # (northing, easting) centres of square test regions
    test_half_width_m: float = TEST_REGION_HALF_WIDTH_M
    eval_runs: list[str] | None = None  # None = all runs
    classes: list[str] = field(default_factory=lambda: list(CLASS_NAMES))
    generator: dict = field(default_factory=dict)  # how it was made (seed, size, command, ...)

    def save(self, path: Path) -> None:
        """Write as pretty JSON (sorted keys, so regenerated files are byte-identical)."""
        path.write_text(json.dumps(asdict(self), indent=2, sort_keys=True) + "\n")

    @classmethod
    def load(cls, path: Path) -> DatasetInfo:
        """Read ``dataset.json``."""
        raw = json.loads(Path(path).read_text())
        raw["test_regions"] = [tuple(r) for r in raw.get("test_regions", [])]
        return cls(**raw)
