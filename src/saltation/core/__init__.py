"""The bottom layer: the version, errors, units, declarations of parameters and keys, atomic writes."""
