"""A kinematic human model that produces realistic skeleton frames.

``poseapp.sim.body``: anthropometric body dimensions and forward kinematics (joint angles ->
positions and NITE-convention orientations). ``poseapp.sim.simulator``: ``Person``,
``BodySimulator`` (a live, steerable frame source) and ``simulate_frames`` (labeled recordings).
Import those modules directly; this package itself stays import-light.
"""
