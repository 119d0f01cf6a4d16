"""Sphinx configuration of the workbook's book (built by ``python3 tasks.py book``, see docs/book.py).

The notebooks are shown as they were last executed: myst-nb reads them with
execution off. Every asset the pages need is bundled with the site: Sphinx's
default theme (alabaster) ships its CSS and JavaScript, no page uses math
(so no MathJax is loaded) and no widget JavaScript is fetched.
"""

project = "WCME reproduction workbook"
author = "the WCME workbook authors"
copyright = "the WCME workbook authors; code MIT, see LICENSE"

extensions = ["myst_nb"]
source_suffix = {".md": "myst-nb", ".ipynb": "myst-nb"}
# speed.md and stabilize.md are README's pages for the benchmark and the command line (they link
# into the repository, outside the book), so the book leaves them out.
exclude_patterns = ["_build", "_extra", "**.ipynb_checkpoints", "speed.md", "stabilize.md"]

# Show the saved outputs; never run a notebook here.
nb_execution_mode = "off"
nb_merge_streams = True
nb_ipywidgets_js = {}
myst_heading_anchors = 3

html_theme = "alabaster"
html_title = "WCME reproduction workbook"
html_static_path = ["_static"]
html_css_files = ["book.css"]
html_extra_path = ["_extra"]
html_copy_source = False
html_show_sourcelink = False
html_last_updated_fmt = None
html_theme_options = {
    "page_width": "1200px",
    "sidebar_width": "260px",
    "body_max_width": "none",
    "show_powered_by": False,
    "description": "Rurainsky's Weight Compensated Motion Estimation, reproduced",
}
html_sidebars = {"**": ["about.html", "navigation.html", "searchbox.html"]}
