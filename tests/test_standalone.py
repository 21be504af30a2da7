"""The repository stands alone: nothing points outside it, and its data are described."""

from __future__ import annotations

import csv
import re
import subprocess

from support import DATA, REPO

# Built from pieces so that this file does not match itself.
OUTSIDE = (b"../" + b"shared", b"DESIGN" + b".md")
SKIP_DIRS = {".git", ".venv", "data", "build", "out", "__pycache__", ".pytest_cache",
             ".hypothesis", ".ruff_cache", ".mypy_cache"}


def repository_files() -> list[str]:
    """Tracked files (``git ls-files``), or every file of a copy without ``.git``."""
    r = subprocess.run(["git", "ls-files", "-z"], cwd=REPO, capture_output=True)
    if r.returncode == 0 and r.stdout:
        return [f for f in r.stdout.decode().split("\0") if f]
    return [str(p.relative_to(REPO)) for p in REPO.rglob("*")
            if p.is_file() and not SKIP_DIRS & set(p.relative_to(REPO).parts)
            and not p.name.endswith(".egg-info")]


def test_no_file_refers_outside_the_repository():
    files = repository_files()
    assert "README.md" in files and "tests/conftest.py" in files
    offenders = []
    for name in files:
        if name.startswith("data/"):
            continue
        path = REPO / name
        if not path.is_file():  # deleted in the working tree, not yet committed
            continue
        for lineno, line in enumerate(path.read_bytes().splitlines(), 1):
            offenders += [f"{name}:{lineno}: {word.decode()}" for word in OUTSIDE
                          if word in line]
    assert not offenders, "references outside the repository:\n" + "\n".join(offenders)


def test_every_recording_is_described_with_its_counts():
    readme = (DATA / "README.md").read_text(encoding="utf-8")
    recordings = sorted(DATA.glob("*.csv"))
    assert {p.name for p in recordings} >= {"cocktail_party.csv", "eth_ucy_zara01.csv",
                                            "eth_ucy_seq_hotel.csv"}
    for p in recordings:
        with p.open(newline="", encoding="utf-8") as fh:
            reader = csv.DictReader(fh)
            rows = list(reader)
            columns = reader.fieldnames or []
        frames = len({r["frame"] for r in rows})
        people = len({r["person"] for r in rows})
        # the file's row of the table: | `name` | columns | frames | rows | people |
        m = re.search(rf"^\| `{re.escape(p.name)}` \| ([^|]+) \| (\d+) \| (\d+) \| (\d+) \|$",
                      readme, flags=re.M)
        assert m, f"{p.name} is not in the table of data/README.md"
        assert [c.strip() for c in m.group(1).split(",")] == columns
        assert (int(m.group(2)), int(m.group(3)), int(m.group(4))) == (frames, len(rows),
                                                                       people)
        # and its paragraph, which names the source repository and commit
        para = [s for s in readme.split("\n\n") if s.startswith(f"**{p.name}**")]
        assert len(para) == 1, f"{p.name}: no paragraph of its own in data/README.md"
        assert re.search(r"github\.com/\S+.*commit\s+[0-9a-f]{7,40}", para[0], flags=re.S), para
