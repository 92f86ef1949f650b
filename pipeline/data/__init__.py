"""Data shipped with the package: the paper's published tables (with citation) and defaults."""
