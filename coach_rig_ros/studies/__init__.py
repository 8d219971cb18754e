"""Studies: parameter sweeps over the model (mode truncation, ...)."""
