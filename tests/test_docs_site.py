"""The documentation site as a reader gets it: built with `mkdocs build --strict`, every page of
docs/ is in the navigation and in the site, the site has a home page, the HTML holds no raw
Sphinx roles, no doctest prompts as text, no code block run into a paragraph, no heading made
from a comment, and the API reference gives every public name of `cram` with a signature."""

from __future__ import annotations

import html
import re
import subprocess
import sys
from pathlib import Path

import pytest

import cram

ROOT = Path(__file__).resolve().parent.parent
DOCS = ROOT / "docs"
yaml = pytest.importorskip("yaml")
pytest.importorskip("mkdocs")
pytest.importorskip("mkdocstrings")

_FENCE_LINE = re.compile(r"^\s*(```|~~~)")
_ROLE = re.compile(r":(?:py:)?(?:class|meth|func|attr|mod|data|exc|obj|const|ref):`|`~cram\.")
_TAG = re.compile(r"<[^>]+>")


def _pages() -> list[Path]:
    return sorted(p for p in DOCS.rglob("*.md") if "hooks" not in p.relative_to(DOCS).parts)


def _nav_files(nav: object) -> list[str]:
    if isinstance(nav, str):
        return [nav]
    if isinstance(nav, list):
        return [f for item in nav for f in _nav_files(item)]
    if isinstance(nav, dict):
        return [f for value in nav.values() for f in _nav_files(value)]
    return []


@pytest.fixture(scope="module")
def site(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("site")
    done = subprocess.run(
        [sys.executable, "-m", "mkdocs", "build", "--strict", "--site-dir", str(out)],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=600,
        env={**__import__("os").environ, "NO_MKDOCS_2_WARNING": "1"},
    )
    assert done.returncode == 0, f"mkdocs build --strict failed:\n{done.stdout}\n{done.stderr}"
    return out


def _html(site: Path, page: Path) -> str:
    return (site / page.relative_to(DOCS).with_suffix(".html")).read_text(encoding="utf-8")


def _text_outside_code(text: str) -> str:
    text = re.sub(r"<pre.*?</pre>", "", text, flags=re.S)
    text = re.sub(r"<code.*?</code>", "", text, flags=re.S)
    return html.unescape(_TAG.sub("", text))


def test_every_page_is_in_the_navigation():
    config = yaml.safe_load((ROOT / "mkdocs.yml").read_text(encoding="utf-8"))
    listed = _nav_files(config["nav"])
    pages = [str(p.relative_to(DOCS)) for p in _pages()]
    assert sorted(listed) == sorted(pages), {
        "not in the navigation": sorted(set(pages) - set(listed)),
        "in the navigation, no such page": sorted(set(listed) - set(pages)),
    }
    assert len(listed) == len(set(listed)), "a page is listed twice"
    titles = re.findall(r"^\s*- ([^:]+):", (ROOT / "mkdocs.yml").read_text(encoding="utf-8"), re.M)
    assert "index.md" == listed[0], "the navigation starts at the home page"
    assert not [t for t in titles if t.strip().startswith("_")], "a private module in the navigation"


def test_every_page_is_built_and_the_site_has_a_home(site: Path):
    built = [(site / p.relative_to(DOCS)).with_suffix(".html") for p in _pages()]
    missing = [str(b.relative_to(site)) for b in built if not b.is_file()]
    assert not missing, f"pages missing from the site: {missing}"
    home = (site / "index.html").read_text(encoding="utf-8")
    assert "<h1" in home and "Two commands" in home
    assert 'href=".."' not in home, "a link to the folder above the site (a 404 on a real host)"


def test_no_raw_roles_or_prompts_in_the_html(site: Path):
    bad = {}
    for page in _pages():
        text = _text_outside_code(_html(site, page))
        found = _ROLE.findall(text) + re.findall(r"^\s*>>> ", text, re.M) + re.findall(r"(?<!`)``[^`]", text)
        if found:
            bad[str(page.relative_to(DOCS))] = found[:5]
    assert not bad, f"raw Sphinx roles, doctest prompts or double backticks shown as text: {bad}"


def _indented_code(lines: list[str]) -> list[int]:
    """First lines of indented code blocks inside a list item: outside a fence, after a
    blank line, indented 6+ spaces under a list (Python-Markdown runs such a block into the
    item's paragraph). A list's code goes in a fenced block, indented as the item's text."""
    out, fenced, in_list = [], False, False
    for i, line in enumerate(lines):
        if _FENCE_LINE.match(line):
            fenced = not fenced
            continue
        if fenced or not line.strip():
            continue
        indent = len(line) - len(line.lstrip(" "))
        if indent == 0:
            in_list = bool(re.match(r"([-*+]|\d+\.) ", line))
        if in_list and i and not lines[i - 1].strip() and indent >= 6:
            out.append(i + 1)
    return out


def test_the_check_for_indented_code_can_fail():
    assert _indented_code(["- a list item:", "", "      x = 1", "      y = 2"]) == [3]
    assert _indented_code(["text", "", "    x = 1"]) == []  # a code block outside a list
    assert _indented_code(["- item", "", "    continued", "```", "", "    code", "```"]) == []


def test_code_blocks_are_fenced_and_rendered(site: Path):
    bad = {}
    for page in _pages():
        lines = page.read_text(encoding="utf-8").splitlines()
        rel = str(page.relative_to(DOCS))
        if indented := _indented_code(lines):
            bad[rel] = f"indented code at lines {indented}: use a fenced block"
            continue
        fences = sum(1 for line in lines if _FENCE_LINE.match(line)) // 2
        pre = _html(site, page).count("<pre")
        if pre < fences:
            bad[rel] = f"{fences} fenced blocks, {pre} rendered as code"
    assert not bad, bad


def test_reference_headings_are_objects(site: Path):
    """A comment in a docstring's code never becomes a heading of the reference."""
    bad = {}
    for page in sorted((DOCS / "api").glob("*.md")):
        text = _html(site, page)
        for _level, attrs, body in re.findall(r"<h([2-6])([^>]*)>(.*?)</h\1>", text, re.S):
            if "doc-heading" not in attrs and page.name != "index.md":
                bad.setdefault(page.name, []).append(html.unescape(_TAG.sub("", body)).strip()[:60])
    assert not bad, f"headings that are no object of the API: {bad}"


def test_every_public_name_has_a_reference_entry_with_a_signature(site: Path):
    text = "".join(_html(site, p) for p in sorted((DOCS / "api").glob("*.md")))
    missing, unsigned = [], []
    for name in cram.__all__:
        anchor = f'id="cram.{name}"'
        at = text.find(anchor)
        if at < 0:
            missing.append(name)
            continue
        value = getattr(cram, name)
        if callable(value) and not (isinstance(value, type) and issubclass(value, BaseException)):
            start = text.find("</h", at)  # the end of this entry's heading
            entry = text[start : text.find('class="doc doc-heading"', start)]
            if "doc-signature" not in entry:
                unsigned.append(name)
    assert not missing, f"public names missing from the reference: {missing}"
    assert not unsigned, f"public callables shown without a signature: {unsigned}"


def test_equations_are_mathml(site: Path):
    notation = (site / "notation.html").read_text(encoding="utf-8")
    assert notation.count("<math") > 20 and "arithmatex" not in notation
    scripts = re.findall(r"<script[^>]*src=\"([^\"]+)\"", notation)
    remote = [s for s in scripts if re.match(r"(https?:)?//", s)]
    assert scripts and not remote, f"the site loads scripts from the network: {remote}"
