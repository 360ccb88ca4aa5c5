"""Tests of the measurements layer (a package so its conftest does not shadow others)."""
