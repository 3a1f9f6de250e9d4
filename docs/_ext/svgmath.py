"""Sphinx extension: equations drawn to SVG at build time with matplotlib's mathtext.

The site's math needs neither JavaScript nor the network: each ``$...$`` and ``$$...$$``
of the pages becomes an ``<img>`` holding its SVG as a data URI, with the TeX as its
``alt`` text. A display block is drawn line by line (lines split at ``\\\\``, ``&``
alignment marks dropped). TeX that mathtext cannot draw is a build warning (an error
under ``-W``), located at the page's line.
"""

from __future__ import annotations

import base64
import html
import io
import re
from functools import cache

from docutils import nodes
from sphinx.application import Sphinx
from sphinx.util import logging

logger = logging.getLogger(__name__)

FONT_SIZE = 12.0
"""Points; the pages' text is about this size."""

_ENVIRONMENT = re.compile(r"\\(begin|end)\{(aligned|align\*?|gathered|split)\}")


@cache
def svg_of(tex: str) -> tuple[str, float]:
    """The data URI of ``tex`` drawn as SVG, and its depth below the baseline (pt)."""
    from matplotlib import mathtext
    from matplotlib.font_manager import FontProperties

    buffer = io.BytesIO()
    depth = mathtext.math_to_image(f"${tex}$", buffer, prop=FontProperties(size=FONT_SIZE),
                                   dpi=72, format="svg")
    data = base64.b64encode(buffer.getvalue()).decode("ascii")
    return f"data:image/svg+xml;base64,{data}", float(depth or 0.0)


def display_lines(latex: str) -> list[str]:
    """A display block's lines, as mathtext draws them (one equation each)."""
    body = _ENVIRONMENT.sub("", latex)
    return [" ".join(line.replace("&", " ").split()) for line in re.split(r"\\\\", body)
            if line.strip()]


def _image(self, node: nodes.Element, tex: str, inline: bool) -> str:
    try:
        uri, depth = svg_of(tex)
    except ValueError as exc:
        logger.warning("mathtext cannot draw %r: %s", tex, str(exc).splitlines()[0],
                       location=node)
        return f"<code>{html.escape(tex)}</code>"
    style = f' style="vertical-align: -{depth:.2f}pt"' if inline else ""
    return f'<img class="math" src="{uri}" alt="{html.escape(tex, quote=True)}"{style}/>'


def visit_inline(self, node: nodes.math) -> None:
    self.body.append(_image(self, node, node.astext(), inline=True))
    raise nodes.SkipNode


def visit_block(self, node: nodes.math_block) -> None:
    lines = "<br/>".join(_image(self, node, line, inline=False)
                         for line in display_lines(node.astext()))
    self.body.append(f'<div class="math-display">{lines}</div>')
    raise nodes.SkipNode


def setup(app: Sphinx) -> dict[str, object]:
    app.add_html_math_renderer("svgmath", (visit_inline, None), (visit_block, None))
    return {"parallel_read_safe": True, "parallel_write_safe": True}
