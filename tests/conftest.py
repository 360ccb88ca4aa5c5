"""Puts tests/ on sys.path so that test modules can ``from _helpers import ...``."""
