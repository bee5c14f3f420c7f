"""poseapp: teach a computer body poses by voice, recognise them live, say them aloud."""

__version__ = "0.1.0"
