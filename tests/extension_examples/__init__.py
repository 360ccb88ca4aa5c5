"""One small module per extension point, each registered by one line in
tests/test_extension_points.py and checked there by its registry's contract."""
