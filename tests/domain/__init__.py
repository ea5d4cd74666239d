"""Tests of the pure domain core ``pipeline.domain`` (a package: tests/test_profiles.py exists)."""
