"""PCAN_API__BLAS_THREADS reaches NumPy's and SciPy's OpenBLAS when the app starts."""

from __future__ import annotations

from fastapi.testclient import TestClient
from threadpoolctl import ThreadpoolController

from service.api.app import create_app
from service.settings import Settings


def test_the_service_sets_its_blas_threads(settings: Settings) -> None:
    blas = ThreadpoolController().select(threading_layer="pthreads")
    assert blas.lib_controllers  # NumPy's OpenBLAS at least
    before = [c.num_threads for c in blas.lib_controllers]
    try:
        for n in (2, 1):
            s = settings.model_copy(
                update={"api": settings.api.model_copy(update={"blas_threads": n})}
            )
            with TestClient(create_app(s)) as client:
                assert client.get("/readyz").status_code == 200
                assert {c.num_threads for c in blas.lib_controllers} == {n}
    finally:
        for c, n in zip(blas.lib_controllers, before, strict=True):
            c.set_num_threads(n)
