"""The documentation: the site builds strictly, the README stays a manual, and no tracked file
dates anything by how the work was organised.

- ``mkdocs build --strict`` (mkdocs.yml: material theme, mkdocstrings API pages) succeeds: no
  broken link or anchor, no missing image, no unparsable docstring; the API page documents
  ``evaluate_population``.
- README.md has at most 300 lines (the measured results live in docs/).
- No git-tracked text file dates anything by how the work was organised: history goes by date,
  version or commit hash. pytest's fixture scope (``scope="session"``) is the one allowed use
  of the word.
"""

from __future__ import annotations

import importlib.util
import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
README_MAX_LINES = 300

# the words are assembled so that this file does not match itself
_WORD = "ses" + "sion"
_PERIOD = "work" + " period"
FORBIDDEN = re.compile(rf"{_WORD}|work[\s_-]+{_PERIOD[5:]}", re.IGNORECASE)
# pytest's fixture scope, e.g. @pytest.fixture(scope="session")
ALLOWED = re.compile(rf"""scope\s*=\s*(["']){_WORD}\1""")


def _has_mkdocs() -> bool:
    return all(
        importlib.util.find_spec(name) is not None
        for name in ("mkdocs", "material", "mkdocstrings", "mkdocstrings_handlers.python")
    )


@pytest.mark.skipif(
    not _has_mkdocs(),
    reason='mkdocs-material / mkdocstrings not installed (pip install -e ".[docs]")',
)
def test_site_builds_strictly_with_the_api_page(tmp_path):
    site = tmp_path / "site"
    env = dict(os.environ, NO_MKDOCS_2_WARNING="1")
    proc = subprocess.run(
        [sys.executable, "-m", "mkdocs", "build", "--strict", "-d", str(site)],
        cwd=ROOT,
        env=env,
        capture_output=True,
        text=True,
        timeout=240,
    )
    log = proc.stdout + proc.stderr
    assert proc.returncode == 0, f"mkdocs build --strict failed:\n{log[-4000:]}"
    assert (site / "index.html").is_file()
    api = site / "api" / "index.html"
    assert api.is_file(), sorted(p.name for p in site.iterdir())
    html = api.read_text(encoding="utf-8")
    # a documented function, with its docstring rendered (not just its name in the nav)
    assert "evaluate_population" in html
    assert "Evaluate genomes (N, L)" in html
    # every report page of the nav is there
    for page in ("reproduction", "optimiser", "sweeps", "thermal", "windows", "performance"):
        assert (site / page / "index.html").is_file(), page


def test_readme_is_a_manual_of_at_most_300_lines():
    lines = (ROOT / "README.md").read_text(encoding="utf-8").splitlines()
    assert len(lines) <= README_MAX_LINES, (
        f"README.md has {len(lines)} lines (at most {README_MAX_LINES}): move results into docs/"
    )


def _tracked_files() -> list[Path]:
    if shutil.which("git") is None or not (ROOT / ".git").exists():
        pytest.skip("not a git checkout: no list of tracked files")
    out = subprocess.run(
        ["git", "ls-files", "-z"], cwd=ROOT, capture_output=True, check=True, timeout=60
    ).stdout
    return [ROOT / name for name in out.decode("utf-8").split("\0") if name]


def _text_lines(path: Path) -> list[str] | None:
    """The file's lines, or None for a binary file (or one removed from the work tree)."""
    try:
        data = path.read_bytes()
    except (FileNotFoundError, IsADirectoryError):
        return None
    if b"\0" in data[:8192]:
        return None
    try:
        return data.decode("utf-8").splitlines()
    except UnicodeDecodeError:
        return None


def forbidden_lines(lines: list[str]) -> list[tuple[int, str]]:
    """(line number, line) of each line with a forbidden word, the fixture scope excepted."""
    return [(i, line) for i, line in enumerate(lines, 1) if FORBIDDEN.search(ALLOWED.sub("", line))]


def test_the_word_filter_allows_only_the_fixture_scope():
    word = _WORD
    assert forbidden_lines([f'@pytest.fixture(scope="{word}")']) == []
    assert forbidden_lines([f"@pytest.fixture(scope='{word}')"]) == []
    assert forbidden_lines([f"measured in {word} 9", f"the {_PERIOD} of 2026"]) == [
        (1, f"measured in {word} 9"),
        (2, f"the {_PERIOD} of 2026"),
    ]
    assert (
        forbidden_lines([f"a {word.capitalize()}-6 sweep", _PERIOD.title().replace(" ", "-")]) != []
    )
    # the scope on a line does not excuse another use on the same line
    assert forbidden_lines([f'scope="{word}"  # built once per {word}']) != []


def test_no_tracked_file_dates_by_how_the_work_was_organised():
    hits = []
    for path in _tracked_files():
        lines = _text_lines(path)
        if lines is None:
            continue
        rel = path.relative_to(ROOT).as_posix()
        hits += [f"{rel}:{i}: {line.strip()[:120]}" for i, line in forbidden_lines(lines)]
    assert not hits, "date by calendar date, version or commit hash instead:\n" + "\n".join(hits)
