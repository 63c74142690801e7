"""The README's Python snippet runs as written, and type-checks with mypy
against the package's stubs (what a user with a type checker sees)."""

import re
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]


def readme_python() -> str:
    """The first ```python block of the README's "## Python" section."""
    text = (REPO / "README.md").read_text()
    section = text.split("\n## Python\n", 1)
    assert len(section) == 2, "README.md has no '## Python' section"
    m = re.search(r"```python\n(.*?)```", section[1], re.S)
    assert m, "no ```python block in the README's Python section"
    return m.group(1)


@pytest.fixture(scope="module")
def snippet(tmp_path_factory) -> Path:
    d = tmp_path_factory.mktemp("readme")
    # the snippet is written to run from the repository's root: its
    # tests/data is linked in, so drag.mcap lands in the temporary folder
    (d / "tests").mkdir()
    (d / "tests" / "data").symlink_to(REPO / "tests" / "data")
    p = d / "readme_snippet.py"
    p.write_text(readme_python())
    return p


def test_readme_snippet_runs(snippet):
    # in its own folder: the snippet writes drag.mcap where it runs
    r = subprocess.run([sys.executable, str(snippet)], cwd=snippet.parent, capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    assert (snippet.parent / "drag.mcap").stat().st_size > 1000
    effort, shape = r.stdout.split(maxsplit=1)
    assert float(effort) > 0 and shape.strip().startswith("(")


def test_readme_snippet_type_checks(snippet, request):
    pytest.importorskip("mypy", reason="mypy is in tools/requirements-dev.txt")
    cache = request.config.cache.mkdir("mypy")
    r = subprocess.run(
        [sys.executable, "-m", "mypy", "--cache-dir", str(cache), "--no-error-summary", str(snippet)],
        cwd=snippet.parent,
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert r.returncode == 0, r.stdout + r.stderr
