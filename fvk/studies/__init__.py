"""Studies of the numerics: error against run time, stability, estimators, the paper's budget."""
