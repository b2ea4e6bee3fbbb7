#!/usr/bin/env python
"""Regenerate Figs. 2-11 of de Ryck, Ansart & Dodds into a directory, with index.md.

    python scripts/make_figures.py --out DIR [--quick]

The same as ``granflow figures --out DIR``: both call
``granflow_fast.figures.make_all(out_dir, quick=False)``.  Works from a checkout without
installing (the repository's src/ is used when the package is not importable).
"""

import os
import sys

try:
    import granflow_fast  # noqa: F401
except ImportError:
    sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "src"))

from granflow_fast import cli  # noqa: E402

if __name__ == "__main__":
    sys.exit(cli.main(["figures", *sys.argv[1:]]))
