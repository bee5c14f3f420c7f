"""Pose grammars (ABNF), shipped inside the package as poseapp.grammars."""
