"""Fixtures of the reliability suite: a tiny real ONNX model and the printed request counts.

``PCAN_FUZZ_EXAMPLES`` raises the number of generated examples per route / parser (the CI default
is small); the totals are printed in pytest's terminal summary.
"""

from __future__ import annotations

from pathlib import Path

import pytest
from relhelpers import COUNTS


@pytest.fixture(scope="session")
def tiny_model(tmp_path_factory) -> Path:
    """A small randomly initialised PCAN (BN given real statistics), exported with parity."""
    from support.tiny import export_tiny_model

    return export_tiny_model(tmp_path_factory.mktemp("tiny_model"), seed=0)


def pytest_terminal_summary(terminalreporter) -> None:
    """Print how many requests / inputs the reliability tests generated."""
    if COUNTS:
        terminalreporter.section("reliability counts")
        for kind, n in sorted(COUNTS.items()):
            terminalreporter.write_line(f"{kind}: {n}")
