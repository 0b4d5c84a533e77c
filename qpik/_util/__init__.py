"""Private helpers: argument checks, read-only state, scenario schemas, output paths, data files."""
