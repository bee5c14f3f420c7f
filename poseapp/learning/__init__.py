"""Learning: trainer (frames + labels -> dataset), features, decision tree, model file, evaluation."""
