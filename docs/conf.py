"""Sphinx configuration of ttbsim's documentation: MyST Markdown pages, the pydata theme, the API by
autodoc (numpydoc sections through napoleon), and the reference pages that are generated from the
code itself (``_ext/ttbsim_reference.py``: the CLI from typer, the scenario schema from the pydantic
models, the HDF5 channels and the limits from their registries). ``.ci/run`` builds it with
warnings as errors (``sphinx-build -W -n``), offline: no page links outside the repository by a
link that Sphinx would have to fetch."""

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parent / "_ext"))

project = "ttbsim"
author = "the ttbsim developers"
copyright = "the ttbsim developers, MIT licence"

extensions = [
    "myst_parser",
    "sphinx.ext.autodoc",
    "sphinx.ext.napoleon",
    "ttbsim_reference",
]
source_suffix = {".md": "markdown"}
root_doc = "index"
exclude_patterns = ["_build", "_ext", "figures/README.md"]
myst_enable_extensions = ["dollarmath", "colon_fence", "deflist"]
myst_heading_anchors = 3

autodoc_member_order = "bysource"
autodoc_typehints = "description"
napoleon_google_docstring = False
napoleon_numpy_docstring = True

html_theme = "pydata_sphinx_theme"
html_title = "ttbsim"
html_static_path: list[str] = []
html_theme_options = {"navigation_with_keys": False, "show_toc_level": 2}
