"""Plots and animations of stored runs."""
