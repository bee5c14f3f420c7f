"""Sessions: teach and recognize, shared by the TUI and the headless runner."""
