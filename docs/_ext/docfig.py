"""Show a dynmodel Figure in a ``.. plot::`` directive of the user guide.

dynmodel's figure functions return :class:`matplotlib.figure.Figure` objects made without pyplot;
the plot directive saves only pyplot's figures, so hand the figure to a pyplot manager.
"""

import matplotlib.pyplot as plt


def show(fig):
    """Register ``fig`` with pyplot so that the plot directive saves it; return it."""
    dummy = plt.figure(figsize=fig.get_size_inches())
    manager = dummy.canvas.manager
    manager.canvas.figure = fig
    fig.set_canvas(manager.canvas)
    return fig


_CACHE = {}


def pipeline():
    """The bundled GRID clips through the default pipeline, computed once per docs build.

    Returns a dict with ``landmarks``, ``models``, ``trajectories``, ``aligned``, ``dynamics``.
    """
    if not _CACHE:
        import dynmodel as dm
        from dynmodel.landmarks.formats import load_grid_landmarks

        landmarks = dm.interpolate_gaps(load_grid_landmarks(), max_gap=2)
        models = dm.fit_face_models(landmarks, progress=False)
        trajectories = dm.project(models, landmarks, space="motion")
        aligned = dm.align(trajectories)
        _CACHE.update(landmarks=landmarks, models=models, trajectories=trajectories, aligned=aligned,
                      dynamics=dm.fit_dynamics(aligned))
    return _CACHE
