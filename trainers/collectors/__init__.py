"""Collection: what the current predictor meets in a round, here (local) or on Ray workers."""
