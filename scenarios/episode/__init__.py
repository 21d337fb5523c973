"""One episode: its spec, the split, fit and predict, execution in the physical scene, the scores, the record."""
