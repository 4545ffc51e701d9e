"""Reports built from the library: figures beside their references, plots."""
