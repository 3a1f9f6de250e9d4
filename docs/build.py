"""Build the documentation site: ``python docs/build.py`` (needs the ``docs`` extra).

Sphinx runs with warnings as errors (``-W``; a broken cross-reference or a link to a
missing file is one), runs the gallery's scripts and writes the site to
``docs/_build/html`` (open ``index.html``; it works offline, search included). Prints
the build's wall time.
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import time
from pathlib import Path

DOCS = Path(__file__).resolve().parent
OUT = DOCS / "_build" / "html"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=OUT,
                        help="output folder (default: %(default)s)")
    parser.add_argument("--examples", default=None, metavar="REGEX",
                        help="run only the gallery scripts whose path matches (default: all)")
    args = parser.parse_args(argv)
    only = ([] if args.examples is None
            else ["-D", f"sphinx_gallery_conf.filename_pattern={args.examples}"])
    start = time.perf_counter()
    status = subprocess.call([sys.executable, "-m", "sphinx", "-W", "--keep-going", "-E",
                              *only, "-b", "html", str(DOCS), str(args.out)])
    print(f"site build: exit {status} in {time.perf_counter() - start:.0f} s -> "
          f"{args.out / 'index.html'}")
    return status


if __name__ == "__main__":
    sys.exit(main())
