"""Offline analysis: figures (matplotlib) from time series."""
