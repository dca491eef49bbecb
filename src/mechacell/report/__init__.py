"""Figures and reports; reads results, never changes the models."""
