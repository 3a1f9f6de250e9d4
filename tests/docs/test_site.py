"""The built documentation site opened in headless Chromium: the index, a gallery page,
a theory page's equations and the search, from the built folder (offline).

The site is built by ``python docs/build.py`` (CI's site step), not by the suite: these
tests skip when ``docs/_build/html`` holds no site, and fail instead under
``IMEKF_SITE_REQUIRED=1`` (set by the CI step that builds it).
"""

from __future__ import annotations

import os

import pytest
from browser_page import screenshot_spread, visit
from doc_pages import ROOT

SITE = ROOT / "docs" / "_build" / "html"
LOADED = "document.readyState === 'complete'"
IMAGES_DRAWN = ("(() => { const all = [...document.images]; return all.length > 0 && "
                "all.every(i => i.complete && i.naturalWidth > 0); })()")


@pytest.fixture(scope="module")
def site():
    if not (SITE / "index.html").is_file():
        reason = f"no built site in {SITE} (python docs/build.py builds it)"
        if os.environ.get("IMEKF_SITE_REQUIRED") == "1":
            pytest.fail(reason)
        pytest.skip(reason)
    return SITE


def _renders(page, ready: str = LOADED, url_query: str = "", **queries: str):
    seen = visit(page, queries, width=1200, height=1600, ready=ready, url_query=url_query)
    assert seen.problems == [], seen.problems
    spread, ink = screenshot_spread(seen.screenshot)
    assert spread > 0.05 and ink > 0.02, f"{page.name}: blank screenshot ({spread}, {ink})"
    return seen.results


def test_the_index_renders(site):
    results = _renders(site / "index.html", links="document.querySelectorAll('a').length")
    assert results["links"] > 20


def test_a_gallery_page_shows_its_figures_and_output(site):
    page = site / "gallery" / "plot_01_paper_experiment.html"
    results = _renders(page, ready=f"{LOADED} && {IMAGES_DRAWN}",
                       figures="document.querySelectorAll('img.sphx-glr-single-img').length",
                       text="document.body.innerText")
    assert results["figures"] >= 1
    assert "steady-state speed error RMS" in results["text"]


def test_the_theory_equations_are_drawn(site):
    results = _renders(site / "model.html", ready=f"{LOADED} && {IMAGES_DRAWN}",
                       equations="document.querySelectorAll('img.math').length")
    assert results["equations"] >= 10


def test_the_search_works_offline(site):
    found = ("document.querySelectorAll('#search-results li').length > 0")
    results = _renders(site / "search.html", ready=f"{LOADED} && {found}", url_query="?q=kalman",
                       hits="[...document.querySelectorAll('#search-results li a')]"
                            ".map(a => a.getAttribute('href'))")
    assert any("estimator" in hit for hit in results["hits"])
