"""Record which web/ sources the committed page bundle was built from (``make web`` runs it).

``service/api/static/ui/bundle.json`` holds the sha256 of web/src, package.json and
package-lock.json together, and of the bundle itself; tests/ui/test_bundle.py recomputes both
on every run (no node needed), so an edit of web/src without ``make web``, or of the bundle by
hand, fails CI. ``python web/record_bundle.py`` writes it; ``--check`` compares and exits 1.
"""

from __future__ import annotations

import hashlib
import json
import sys
from pathlib import Path

WEB = Path(__file__).resolve().parent
BUNDLE = WEB.parent / "service" / "api" / "static" / "ui" / "app.js"
RECORD = BUNDLE.parent / "bundle.json"


def source_hash() -> str:
    """sha256 over the relative path and bytes of every build input, in path order."""
    h = hashlib.sha256()
    files = sorted(p for p in (WEB / "src").rglob("*") if p.is_file())
    for p in [*files, WEB / "package.json", WEB / "package-lock.json"]:
        h.update(str(p.relative_to(WEB)).encode() + b"\0" + p.read_bytes() + b"\0")
    return h.hexdigest()


def current() -> dict[str, str]:
    return {
        "web_sources_sha256": source_hash(),
        "bundle_sha256": hashlib.sha256(BUNDLE.read_bytes()).hexdigest(),
    }


if __name__ == "__main__":
    if "--check" in sys.argv[1:]:
        ok = json.loads(RECORD.read_text()) == current()
        print("bundle.json matches" if ok else "stale: run `make web` and commit the bundle")
        sys.exit(0 if ok else 1)
    RECORD.write_text(json.dumps(current(), indent=1) + "\n")
    print(f"wrote {RECORD}")
