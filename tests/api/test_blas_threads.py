"""PCAN_API__BLAS_THREADS reaches NumPy's and SciPy's OpenBLAS when the app starts.

Checked in a fresh interpreter: OpenBLAS cannot be raised above the thread count it started with,
and a test process (a pytest-xdist worker, after other tests) may have started it lower."""

from __future__ import annotations

import json
import os
import subprocess
import sys

from service.settings import Settings

PROBE = """
import json, sys
from fastapi.testclient import TestClient
from threadpoolctl import ThreadpoolController
from service.api.app import create_app
from service.settings import Settings

settings = Settings.model_validate_json(sys.stdin.read())
blas = ThreadpoolController().select(threading_layer="pthreads")
got = {"libraries": len(blas.lib_controllers)}
for n in (2, 1):
    s = settings.model_copy(update={"api": settings.api.model_copy(update={"blas_threads": n})})
    with TestClient(create_app(s)) as client:
        threads = sorted({c.num_threads for c in blas.lib_controllers})
        got[n] = [client.get("/readyz").status_code, threads]
print(json.dumps(got))
"""


def test_the_service_sets_its_blas_threads(settings: Settings) -> None:
    out = subprocess.run(
        [sys.executable, "-c", PROBE],
        input=settings.model_dump_json(),
        capture_output=True,
        text=True,
        timeout=300,
        env={**os.environ, "OPENBLAS_NUM_THREADS": "2"},  # room for the raise to 2
    )
    assert out.returncode == 0, out.stderr[-3000:]
    got = json.loads(out.stdout.strip().splitlines()[-1])
    assert got["libraries"] >= 1  # NumPy's OpenBLAS at least
    assert got["2"] == [200, [2]] and got["1"] == [200, [1]]
