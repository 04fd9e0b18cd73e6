"""Fixtures of the reliability suite: a tiny real ONNX model and the printed request counts.

``PCAN_FUZZ_EXAMPLES`` raises the number of generated examples per route / parser (the CI default
is small); the totals are printed in pytest's terminal summary.
"""

from __future__ import annotations

from relhelpers import COUNTS


def pytest_terminal_summary(terminalreporter) -> None:
    """Print how many requests / inputs the reliability tests generated."""
    if COUNTS:
        terminalreporter.section("reliability counts")
        for kind, n in sorted(COUNTS.items()):
            terminalreporter.write_line(f"{kind}: {n}")
