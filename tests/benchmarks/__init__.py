"""Tests of the benchmarks' own machinery (not of their figures)."""
