"""Textual front end: ``app`` (the App and the CLI entry points ``run_teach_tui``,
``run_recognize_tui``, ``run_demo_tui``), ``screens``, ``widgets``, ``sources`` (the glue that
feeds the session objects from the screen's timer) and one stylesheet, ``poseapp.tcss``."""
