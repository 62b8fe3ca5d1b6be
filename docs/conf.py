"""Sphinx configuration of the isdref documentation (``make docs``).

Sphinx with numpydoc, autodoc/autosummary and sphinx-gallery (chosen over MkDocs: the
docstrings are numpydoc, as in python-control, scipy and MuJoCo's Python tooling, and
sphinx-gallery runs the examples and embeds their figures). Pages are Markdown (MyST).
Set ``ISDREF_DOCS_RUN_EXAMPLES=0`` for a build that does not execute the examples.
"""
import os
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import isdref  # noqa: E402

project = "isdref"
author = "the isdref developers"
copyright = "2026, the isdref developers"
release = version = isdref.__version__

extensions = ["sphinx.ext.autodoc", "sphinx.ext.autosummary", "sphinx.ext.mathjax",
              "numpydoc", "myst_parser", "sphinx_gallery.gen_gallery"]
source_suffix = {".rst": "restructuredtext", ".md": "markdown"}
exclude_patterns = ["_build", "auto_examples/*.ipynb", "auto_examples/*.py",
                    "auto_examples/*.zip", "auto_examples/*.md5", "auto_examples/*.json"]
myst_heading_anchors = 3
autosummary_generate = True
autodoc_default_options = {"members": False}
numpydoc_show_class_members = False
numpydoc_validation_checks = set()     # validated by tests/test_docs.py on the public API
suppress_warnings = ["myst.xref_missing"]   # links to repository files outside the docs

html_theme = "pydata_sphinx_theme"
html_title = f"isdref {release}"
html_static_path = []
html_theme_options = {"navigation_with_keys": False, "show_toc_level": 2}

sphinx_gallery_conf = {
    "examples_dirs": str(ROOT / "examples"),
    "gallery_dirs": "auto_examples",
    "filename_pattern": r"/.*\.py$",           # every example is executed
    "plot_gallery": os.environ.get("ISDREF_DOCS_RUN_EXAMPLES", "1") != "0",
    "download_all_examples": False,
    "remove_config_comments": True,
    "within_subsection_order": "FileNameSortKey",
    "abort_on_example_error": True,
}
