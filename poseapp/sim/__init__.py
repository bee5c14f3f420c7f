"""A kinematic human model that produces realistic skeleton frames."""
