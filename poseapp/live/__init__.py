"""Recognition: per-user classifier with stable pose events, and the teller."""
