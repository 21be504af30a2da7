"""The README's examples run as written."""

from __future__ import annotations

import re
import subprocess
import sys

from conftest import REPO


def python_blocks() -> list[str]:
    text = (REPO / "README.md").read_text()
    return re.findall(r"```python\n(.*?)```", text, flags=re.S)


def test_readme_opens_with_the_two_setup_commands():
    text = (REPO / "README.md").read_text()
    first = re.search(r"```sh\n(.*?)```", text, flags=re.S).group(1).splitlines()
    assert [line.split()[:2] for line in first] == [["make", "demo"], ["make", "test"]]


def test_readme_python_examples_run_without_leak_reports(tmp_path):
    blocks = python_blocks()
    assert len(blocks) >= 2
    for i, code in enumerate(blocks):
        script = tmp_path / f"block{i}.py"
        script.write_text(code)
        r = subprocess.run([sys.executable, str(script)], capture_output=True, text=True,
                           cwd=tmp_path, timeout=300)
        assert r.returncode == 0, f"README block {i} failed:\n{r.stderr[-2000:]}"
        assert "leaked" not in r.stderr
        assert "Traceback" not in r.stderr
