"""Metrics, figures and reports from run folders (runs no simulation)."""
