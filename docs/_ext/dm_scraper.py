"""A sphinx-gallery image scraper for dynmodel's figures.

dynmodel's figure functions build :class:`matplotlib.figure.Figure` objects directly (no pyplot,
so they never touch a user's global matplotlib state). sphinx-gallery's own scraper sees only
pyplot figures; this one also saves every ``Figure`` that an example's code block bound to a
name (``fig = time_maps_figure(aligned)``), once each.
"""

from __future__ import annotations

from matplotlib.figure import Figure


def scrape(block, block_vars, gallery_conf, **kwargs):
    from sphinx_gallery.scrapers import figure_rst, matplotlib_scraper

    seen = block_vars.setdefault("_dm_seen_figures", set())
    paths = []
    for value in list(block_vars["example_globals"].values()):
        if isinstance(value, Figure) and id(value) not in seen and value.canvas.manager is None:
            seen.add(id(value))
            path = next(block_vars["image_path_iterator"])
            value.savefig(path, dpi=110, bbox_inches="tight")
            paths.append(path)
    rst = figure_rst(paths, gallery_conf["src_dir"]) if paths else ""
    return rst + matplotlib_scraper(block, block_vars, gallery_conf, **kwargs)


def _get_sg_image_scraper():
    return scrape
