"""Sphinx configuration: the API from the numpydoc docstrings (autodoc + numpydoc), the sidecar's fields,
the exports and the tutorial. Build: python -m sphinx -W --keep-going -b html docs docs/_build/html"""

from importlib import metadata

project = "selfimpact"
author = "selfimpact contributors"
release = metadata.version("selfimpact")
version = release

extensions = ["sphinx.ext.autodoc", "numpydoc"]
exclude_patterns = ["_build"]
html_theme = "alabaster"
html_static_path: list[str] = []

# the members each class page shows are listed in api.rst; numpydoc's own member tables would repeat the
# Attributes sections (and need autosummary stubs)
numpydoc_show_class_members = False
numpydoc_class_members_toctree = False
autodoc_member_order = "bysource"
autodoc_typehints = "none"          # the numpydoc Parameters sections carry types and units
autoclass_content = "class"
