"""Sphinx configuration of the imekf site (``python docs/build.py`` builds it).

The pages are the Markdown of ``docs/`` (MyST), the API reference comes from the
numpydoc docstrings, and the gallery runs the scripts of ``docs/examples/`` at build
time (sphinx-gallery). Equations are drawn to SVG at build time (``_ext/svgmath.py``),
so the built folder needs no network, for the math or the search.
"""

from __future__ import annotations

import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE / "_ext"))

import imekf  # noqa: E402

project = "imekf"
author = "imekf contributors"
copyright = "imekf contributors, MIT licence"
release = version = imekf.__version__

extensions = [
    "myst_parser",
    "numpydoc",
    "sphinx.ext.autodoc",
    "sphinx.ext.autosummary",
    "sphinx.ext.intersphinx",
    "sphinx_gallery.gen_gallery",
    "sphinx_copybutton",
    "svgmath",
]

source_suffix = {".rst": "restructuredtext", ".md": "markdown"}
root_doc = "index"
exclude_patterns = ["_build", "examples/README.rst", "**/GALLERY_HEADER.rst"]
nitpicky = False
suppress_warnings: list[str] = []

# Markdown: $...$ and $$...$$ math, heading anchors for the pages' #section links
myst_enable_extensions = ["dollarmath", "amsmath", "colon_fence", "deflist"]
myst_heading_anchors = 3
myst_dmath_double_inline = True

# API reference: numpydoc sections, one page per function or class
autosummary_generate = True
autodoc_typehints = "none"
autodoc_member_order = "bysource"
numpydoc_show_class_members = False
numpydoc_class_members_toctree = False
numpydoc_xref_param_type = False
intersphinx_mapping: dict[str, tuple[str, str | None]] = {}

sphinx_gallery_conf = {
    "examples_dirs": "examples",
    "gallery_dirs": "gallery",
    "filename_pattern": r"/plot_",
    "download_all_examples": False,
    "remove_config_comments": True,
    "within_subsection_order": "FileNameSortKey",
    "abort_on_example_error": True,
    "show_memory": False,
    "write_computation_times": False,
    "matplotlib_animations": False,
    "image_scrapers": ("matplotlib",),
}

html_theme = "furo"
html_title = f"imekf {release}"
html_static_path: list[str] = []
html_math_renderer = "svgmath"
html_show_sourcelink = False
html_copy_source = False
# search results without the pages' summaries: those are fetched, which a browser
# refuses for file:// pages; the index itself (searchindex.js) loads offline
html_show_search_summary = False

# The docstrings write a magnitude as |psi_r| (as the terminal shows them); in
# reStructuredText that is a substitution, defined here as the same text.
_BARS = ("psi_r", "true speed - reference", "a*", "psi_r_hat", "i_q*", "i_dq*")
rst_prolog = "\n".join(f".. |{name}| replace:: \\|{name}\\|" for name in _BARS)
