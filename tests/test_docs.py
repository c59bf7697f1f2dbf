"""The documentation stands alone and its examples run: every link in README.md and docs/
resolves to a file of the repository, the README's Python block runs as written, and the
docstring examples of the installed package pass as doctests."""

from __future__ import annotations

import doctest
import importlib
import pkgutil
import re
from pathlib import Path

import pytest

import cram

ROOT = Path(__file__).resolve().parent.parent
PAGES = [ROOT / "README.md", *sorted(p for p in (ROOT / "docs").rglob("*.md") if "hooks" not in p.parts)]

# [text](target) and ![alt](target), <scheme:...> autolinks, and bare URLs.
_INLINE = re.compile(r"!?\[[^\]]*\]\(\s*<?([^)\s>]+)>?(?:\s+\"[^\"]*\")?\s*\)")
_AUTOLINK = re.compile(r"<([a-zA-Z][a-zA-Z0-9+.-]*:[^>\s]+)>")
_BARE_URL = re.compile(r"\b(?:https?|ftp|file)://[^\s>)]+")
_REFERENCE = re.compile(r"^\s*\[[^\]]+\]:\s*(\S+)", re.M)
_FENCE = re.compile(r"^```.*?^```", re.M | re.S)


def _links(text: str) -> list[str]:
    text = _FENCE.sub("", text)  # code blocks hold no links
    found = (
        _INLINE.findall(text) + _AUTOLINK.findall(text) + _BARE_URL.findall(text) + _REFERENCE.findall(text)
    )
    return list(dict.fromkeys(found))


def _check_link(page: Path, target: str) -> str | None:
    """Why ``target`` (a link on ``page``) is not a file of the repository, or None."""
    if re.match(r"^[a-zA-Z][a-zA-Z0-9+.-]*:", target):
        return "points outside the repository"
    path = target.split("#", 1)[0]
    if not path:
        return None  # an anchor on the same page
    resolved = (page.parent / path).resolve()
    if ROOT not in (resolved, *resolved.parents):
        return "leaves the repository"
    if not resolved.exists():
        return "does not exist"
    return None


def test_pages_are_found():
    assert ROOT / "README.md" in PAGES and len(PAGES) >= 6


@pytest.mark.parametrize("page", PAGES, ids=lambda p: str(p.relative_to(ROOT)))
def test_links_resolve_inside_the_repository(page: Path):
    text = page.read_text(encoding="utf-8")
    bad = [(t, why) for t in _links(text) if (why := _check_link(page, t)) is not None]
    assert not bad, f"{page.relative_to(ROOT)}: {bad}"
    assert "../shared" not in text and not re.search(r"\bSPEC\b", text)


def test_the_link_check_can_fail(tmp_path: Path):
    page = ROOT / "docs" / "model.md"
    assert _check_link(page, "https://example.org") is not None
    assert _check_link(page, "../../outside.md") == "leaves the repository"
    assert _check_link(page, "no-such-page.md") == "does not exist"
    assert _check_link(page, "network.md#memory") is None
    assert _links("see [a](b.md) and <https://x.org>\n```\n[c](d)\n```\n") == ["b.md", "https://x.org"]


def test_readme_python_block_runs(tmp_path: Path, monkeypatch: pytest.MonkeyPatch):
    text = (ROOT / "README.md").read_text(encoding="utf-8")
    blocks = re.findall(r"^```python\n(.*?)^```", text, re.M | re.S)
    assert blocks, "the README has a Python example"
    monkeypatch.chdir(tmp_path)  # it writes a checkpoint
    namespace: dict = {}
    for block in blocks:
        exec(compile(block, "README.md", "exec"), namespace)
    assert (tmp_path / "e.ckpt").exists()
    result = namespace["result"]
    assert result.rms_tip_error.shape == (100,)
    assert result.rms_tip_error[-1] < result.rms_tip_error[0]


def _modules() -> list:
    """The package's modules, less those whose optional dependency is not installed."""
    names = [cram.__name__] + [f"cram.{m.name}" for m in pkgutil.iter_modules(cram.__path__)]
    modules = []
    for name in names:
        if name.endswith("__main__"):
            continue
        try:
            modules.append(importlib.import_module(name))
        except ModuleNotFoundError as e:
            if e.name is None or e.name.split(".")[0] == "cram":
                raise
    return modules


def test_docstring_examples_run():
    finder, runner = doctest.DocTestFinder(), doctest.DocTestRunner(optionflags=doctest.ELLIPSIS)
    attempted = 0
    for module in _modules():
        for test in finder.find(module):
            result = runner.run(test)
            attempted += result.attempted
    assert runner.failures == 0, f"{runner.failures} docstring example(s) failed (printed above)"
    assert attempted >= 10, f"only {attempted} docstring examples found"
