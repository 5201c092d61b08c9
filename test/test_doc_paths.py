"""Every repository path a document, docstring or comment names exists, and none points outside
the repository (a reader of a clone has only the clone).
"""

from __future__ import annotations

import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
TOP = ("docs/", "src/", "test/", "examples/", "docker/", ".ci/")
PATH = re.compile(r"(?<![\w/.-])((?:\.\./)?(?:docs|src|test|examples|docker|\.ci|shared)/[\w./-]+)")


def _placeholder(path: str) -> bool:
    """``campaigns/S.yaml``, ``run_<UTC time>``, ``{a,b}.py``: a pattern, not a path."""
    stem = path.rstrip("/").rsplit("/", 1)[-1].split(".")[0]
    return any(ch in path for ch in "*{<") or stem.isupper() or stem.endswith("_")


def _texts() -> list[Path]:
    files = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]
    for top in ("src", "test", "examples"):
        files += sorted((ROOT / top).rglob("*.py"))
    return files


def test_every_named_path_exists_in_the_repository():
    missing, outside = [], []
    for f in _texts():
        for n, line in enumerate(f.read_text().splitlines(), 1):
            for m in PATH.finditer(line):
                path = m.group(1).rstrip(".,:;)")
                where = f"{f.relative_to(ROOT)}:{n}: {path}"
                if path.startswith(("../", "shared/")):
                    outside.append(where)
                elif path.startswith(TOP) and not _placeholder(path):
                    if not (ROOT / path).exists():
                        missing.append(where)
    assert not outside, "paths outside the repository:\n" + "\n".join(outside)
    assert not missing, "paths that do not exist:\n" + "\n".join(missing)
