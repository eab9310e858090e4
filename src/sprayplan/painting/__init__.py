"""Painting: a part in, a gun program and the film it lays down out.

One stage per module, chained in :func:`.paint.paint` (in the spirit of ROS-Industrial
noether's mesh modifiers -> tool-path planners -> tool-path modifiers):

* :mod:`.part`: what is painted (a panel or a mesh) and the surface points of the film;
* :mod:`.strokes`: stroke planners over a part (the brush and the raster settings);
* :mod:`.raster`: strokes joined by U-turns into one pose sequence;
* :mod:`.program`: approach, the look-ahead over the raster, retract, gun events;
* :mod:`.surface_speed`: the TCP speed along the strokes from the surface's curvature;
* :mod:`.film`: the deposition model;
* :mod:`.job`: the job file; :mod:`.paint`: the chain itself.

A new stage (a surface fit, a patch splitter, an edge pass, a speed optimiser) is one new
module here plus one line in :func:`.paint.paint`.

May import: :mod:`sprayplan.planning`, :mod:`sprayplan.kinematics`, :mod:`sprayplan.cell`,
:mod:`sprayplan.scenario` (a job reads its robot and limits like a scenario) and below.
"""
