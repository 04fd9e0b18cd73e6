"""Domain errors. Core modules raise these; the API maps them to HTTP status codes in one place.

Each error carries a stable ``type`` slug, a human ``title`` and an optional ``field`` naming the
input that was wrong, so the HTTP layer can render one problem-JSON shape for all of them.
"""

from __future__ import annotations


class PcanError(Exception):
    """Base of every domain error."""

    type: str = "pcan-error"
    title: str = "Error"
    status: int = 400  # HTTP status the API layer uses; core code never looks at it

    def __init__(self, detail: str, *, field: str | None = None) -> None:
        super().__init__(detail)
        self.detail = detail
        self.field = field


# --- client mistakes: bad input data -------------------------------------------------------------
class InvalidInput(PcanError):
    type = "invalid-input"
    title = "Invalid input"
    status = 422


class UnsupportedFormat(InvalidInput):
    type = "unsupported-format"
    title = "Unsupported point-cloud format"
    status = 415


class AmbiguousFormat(InvalidInput):
    type = "ambiguous-format"
    title = "Point-cloud format is ambiguous"
    status = 422


class CorruptFile(InvalidInput):
    """Truncated data, wrong byte multiple, lying header, unparsable bytes."""

    type = "corrupt-file"
    title = "Corrupt or truncated point-cloud file"
    status = 422


class NonFiniteValues(InvalidInput):
    type = "non-finite-values"
    title = "Point cloud contains NaN or infinite values"
    status = 422


class EmptyCloud(InvalidInput):
    type = "empty-cloud"
    title = "Point cloud has no points"
    status = 422


class TooManyPoints(InvalidInput):
    type = "too-many-points"
    title = "Point cloud has more points than allowed"
    status = 413


class TooFewPoints(InvalidInput):
    """Too few usable points left after cropping / ground removal."""

    type = "too-few-points"
    title = "Too few usable points"
    status = 422


class PayloadTooLarge(PcanError):
    type = "payload-too-large"
    title = "Request body too large"
    status = 413


# --- resources ------------------------------------------------------------------------------------
class NotFound(PcanError):
    type = "not-found"
    title = "Not found"
    status = 404


class AlreadyExists(PcanError):
    type = "already-exists"
    title = "Already exists"
    status = 409


# --- server-side state ----------------------------------------------------------------------------
class ModelMismatch(PcanError):
    """An index or stored descriptors were computed by another model (sha differs)."""

    type = "model-mismatch"
    title = "Index was built with a different model"
    status = 409


class ManifestError(PcanError):
    type = "manifest-error"
    title = "Model manifest does not match the model"
    status = 500


class NotReady(PcanError):
    type = "not-ready"
    title = "Service not ready"
    status = 503


class StorageUnavailable(PcanError):
    """The data directory cannot be written (read-only, full, I/O error); reads still work."""

    type = "storage-unavailable"
    title = "Storage unavailable"
    status = 503


class CorruptCloud(PcanError):
    """A stored cloud blob cannot be decoded (truncated, damaged, or of an unknown format)."""

    type = "corrupt-cloud"
    title = "Stored cloud unreadable"
    status = 409


class VectorStoreUnavailable(PcanError):
    """The vector engine (a Milvus server or Milvus Lite file) cannot be reached or refused."""

    type = "vector-store-unavailable"
    title = "Vector store unavailable"
    status = 503


class Overloaded(PcanError):
    """A bounded queue is full: the client should retry after ``retry_after_s``."""

    type = "overloaded"
    title = "Service overloaded"
    status = 503

    def __init__(self, detail: str, *, retry_after_s: float = 1.0, status: int = 503) -> None:
        super().__init__(detail)
        self.retry_after_s = float(retry_after_s)
        self.status = status
