"""See a motion in 3D (issue 19): the scene of a trajectory file and its renderers.

Modules, in dependency order:

* :mod:`repro.viz.samples`: the adapter to the verification (dense samples at the frames);
* :mod:`repro.viz.scene`: renderer-independent nodes and shapes;
* :mod:`repro.viz.robot`: the robot (meshes or primitives);
* :mod:`repro.viz.environment`: floor, table, wall (a dataclass list);
* :mod:`repro.viz.overlays`: force arrows, friction cones, CoM, support polygon;
* :mod:`repro.viz.motion`: :func:`build_scene` of a trajectory;
* :mod:`repro.viz.html`: the self-contained meshcat page; :mod:`repro.viz.raster`: GIF
  and images with matplotlib;
* :mod:`repro.viz.animate`: both outputs of one file (``repro animate``).

Optional dependencies (group ``viz``): ``meshcat`` for the page, ``fast-simplification``
for decimating meshes.

Entry points: :func:`repro.viz.animate.animate` (a file to its page and GIF) and
:func:`repro.viz.motion.build_scene` (the inspectable scene).
"""
