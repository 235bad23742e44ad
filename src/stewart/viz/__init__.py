"""Pictures of a platform in motion: ``stewart animate`` and the pieces it is made of.

* :mod:`.run_folder`: read a ``stewart run`` output folder back (tables, summary, scenario);
* :mod:`.poses`: the frames' times and the platform's points at each (numpy only);
* :mod:`.animate`: the plotly figure, the self-contained HTML file and an embeddable fragment;
* the ``stewart animate`` command itself is :mod:`stewart.cli.animate` (``--video`` renders
  through :mod:`stewart.mujoco_plant.video`).

plotly is imported by :mod:`.animate` alone, and only when a figure is built, so that importing
:mod:`stewart` (and starting the command line) stays fast.
"""

__all__: list[str] = []
