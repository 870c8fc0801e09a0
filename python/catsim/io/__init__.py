"""Results files: runs to and from results.json and CSV."""
