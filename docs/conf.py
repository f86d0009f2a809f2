"""Sphinx configuration of dmpkit's documentation: the guide (Markdown) and the API reference.

Sphinx with autodoc, autosummary and numpydoc renders the package's numpydoc docstrings, their
``.. math::`` blocks and References sections as they are; the guide pages are Markdown read by
MyST. ``sphinx-build -W`` (warnings as errors) runs in CI.
"""

import shutil
import types
from importlib import metadata
from pathlib import Path

import dmpkit

project = "dmpkit"
author = "dmpkit developers"
copyright = "2026, dmpkit developers"
release = metadata.version("dmpkit")
version = release

extensions = [
    "sphinx.ext.autodoc",
    "sphinx.ext.autosummary",
    "sphinx.ext.mathjax",
    "sphinx.ext.viewcode",
    "numpydoc",
    "myst_parser",
]

source_suffix = {".rst": "restructuredtext", ".md": "markdown"}
root_doc = "index"
exclude_patterns = ["_build"]
templates_path = ["_templates"]

autosummary_generate = True
autosummary_imported_members = False
autodoc_default_options = {"members": True, "show-inheritance": True}
autodoc_member_order = "bysource"
autodoc_typehints = "none"
numpydoc_show_class_members = False
numpydoc_class_members_toctree = False
numpydoc_xref_param_type = False

myst_enable_extensions = ["dollarmath", "amsmath"]
myst_heading_anchors = 3
suppress_warnings = ["myst.xref_missing"]

html_theme = "pydata_sphinx_theme"
html_title = f"dmpkit {release}"
html_theme_options = {"navigation_depth": 3, "show_toc_level": 2}


def _write_exports() -> None:
    """Write the autosummary of the names ``import dmpkit`` gives, each under its own module.

    ``api/index.rst`` includes the file, so the list follows ``dmpkit.__all__`` and every entry
    links to the page of the module that defines the name.
    """
    lines = [".. autosummary::", "   :nosignatures:", ""]
    for name in dmpkit.__all__:
        module = getattr(getattr(dmpkit, name), "__module__", None)
        if module is not None and not name.startswith("_"):
            lines.append(f"   ~{module}.{name}")
    out = Path(__file__).parent / "api" / "generated" / "exports.inc"
    # Pages of names that moved to another module would otherwise linger from an earlier build.
    shutil.rmtree(out.parent, ignore_errors=True)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text("\n".join(lines) + "\n")


_write_exports()


def _alias_signature(app, what, name, obj, options, signature, return_annotation):
    """Give a type alias (e.g. ``Job = tuple[np.ndarray, int]``) no signature.

    numpydoc would otherwise try to format the alias's call signature and fail; returning a
    value here, before numpydoc's handler, stops that.
    """
    if what == "data" and isinstance(obj, types.GenericAlias):
        return None, None
    return None


def setup(app):
    """Connect :func:`_alias_signature` ahead of numpydoc's signature handler."""
    app.connect("autodoc-process-signature", _alias_signature, priority=400)
