"""MkDocs hook: the site's equations become MathML at build time.

`pymdownx.arithmatex` (generic mode) marks ``$...$`` and ``$$...$$`` in the pages and in the
docstrings of the API reference; this hook turns each marked span into MathML with
`latex2mathml`, which every current browser renders natively. The site loads no script and no
font for its mathematics, so it reads the same offline.
"""

from __future__ import annotations

import html
import re

from latex2mathml.converter import convert

_INLINE = re.compile(r'<span class="arithmatex">\\\((.*?)\\\)</span>', re.S)
_BLOCK = re.compile(r'<div class="arithmatex">\\\[(.*?)\\\]</div>', re.S)


def _render(latex: str, display: str) -> str:
    return convert(html.unescape(latex).strip(), display=display)


def on_page_content(content: str, **_: object) -> str:
    content = _BLOCK.sub(lambda m: f'<div class="math">{_render(m.group(1), "block")}</div>', content)
    return _INLINE.sub(lambda m: _render(m.group(1), "inline"), content)
