"""Project-level checks: settings documented in the README exist; CI fails on "no tests"."""

from __future__ import annotations

import re
import subprocess
from pathlib import Path

from service.settings import Settings

REPO = Path(__file__).resolve().parents[1]


def _env_names() -> set[str]:
    names = {"PCAN_LOG_LEVEL"}
    for section, field in Settings.model_fields.items():
        sub = getattr(field.annotation, "model_fields", None)
        for name in sub or ():
            names.add(f"PCAN_{section.upper()}__{name.upper()}")
    return names


def test_readme_configuration_table_matches_settings() -> None:
    readme = (REPO / "README.md").read_text()
    documented = set(re.findall(r"`(PCAN_[A-Z0-9_]+)`", readme))
    known = _env_names()
    assert documented <= known, f"README names unknown settings: {sorted(documented - known)}"
    assert known <= documented, f"settings missing from README: {sorted(known - documented)}"


def test_readme_starts_with_the_two_commands() -> None:
    head = (REPO / "README.md").read_text()[:1500]
    assert "make serve" in head and "make test" in head


def test_make_test_fails_when_no_test_is_collected() -> None:
    out = subprocess.run(
        ["make", "-s", "test", "PYTEST_ARGS=-k no_such_test_name_zzz -p no:cacheprovider"],
        cwd=REPO,
        capture_output=True,
        text=True,
    )
    assert out.returncode != 0
    assert "collected no tests" in out.stderr
    assert "make test" in (REPO / ".ci" / "run").read_text()


def test_storage_has_one_door_map_index() -> None:
    """Outside ``service/index``, code reaches storage through ``MapIndex`` only: no
    ``<something>.catalog`` but the settings section of that name."""
    import ast

    root = Path(__file__).resolve().parents[1] / "service"
    found = []
    for path in sorted(root.rglob("*.py")):
        if path.relative_to(root).parts[0] == "index":
            continue
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.Attribute) and node.attr == "catalog":
                base = ast.unparse(node.value)
                settings_section = base == "settings" or (
                    base == "self" and path.name == "settings.py"
                )
                if not settings_section:
                    found.append(f"{path.relative_to(root)}:{node.lineno}: {base}.catalog")
    assert not found, found
