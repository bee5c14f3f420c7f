"""Demo assets (session scripts), shipped inside the package as poseapp.assets."""
