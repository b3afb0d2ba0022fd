"""Sphinx configuration of fvk's documentation (MyST Markdown, the PyData theme; builds offline)."""

import os
import sys

sys.path.insert(0, os.path.abspath(".."))
sys.path.insert(0, os.path.abspath(os.path.dirname(__file__)))
import fvk  # noqa: E402

project = "fvk"
author = "the fvk developers"
copyright = "2026, the fvk developers"
version = release = fvk.__version__

extensions = ["myst_parser", "sphinx.ext.autodoc", "sphinx.ext.napoleon", "sphinx.ext.mathjax", "sphinxarg.ext",
              "sphinx.ext.viewcode"]
source_suffix = {".md": "markdown", ".rst": "restructuredtext"}
exclude_patterns = ["_build", "**/*.py", "_cli.py"]
myst_enable_extensions = ["dollarmath", "colon_fence"]
myst_heading_anchors = 3
autodoc_member_order = "bysource"
autodoc_typehints = "description"
html_theme = "pydata_sphinx_theme"
html_title = f"fvk {release}"
html_theme_options = {"navigation_with_keys": False, "show_toc_level": 2}
html_static_path = []


def _variables_table(path):
    """The run files' estimator fields as a Markdown table, from the registry (fvk.estimators.RUN_VARIABLES)."""
    from fvk.estimators import RUN_VARIABLES

    rows = ["| name | meaning | lags | slim |", "| --- | --- | --- | --- |"]
    for v in RUN_VARIABLES:
        rows.append(f"| `{v.name}` | {v.long_name} | {'yes' if v.lags else 'S(0) only'} | {v.slim} |")
    text = "\n".join(rows) + "\n"
    if not os.path.exists(path) or open(path).read() != text:
        with open(path, "w") as f:
            f.write(text)


_variables_table(os.path.join(os.path.dirname(__file__), "guide", "_variables.md"))


def _plain_text_docstring(app, what, name, obj, options, lines):
    """fvk's docstrings write |n| for a modulus; reStructuredText would read |...| as a substitution."""
    lines[:] = [line.replace("|", r"\|") for line in lines]


def setup(app):
    app.connect("autodoc-process-docstring", _plain_text_docstring)
