"""Metrics, figures and reports from run folders (runs no simulation).

- ``metrics``: every metric, one definition each (search speed, search rate, bound).
- ``bootstrap``: the seeded percentile intervals of every table and figure.
- ``runs``: run folders read and checked for the analysis, with their provenance.
- ``tables``: episodes grouped per method x setting x world, summary rows.
- ``paper``: the paper's reported numbers.
- ``figures``: writing a figure (PNG, PDF, JSON sidecar; atomic).
- ``fig7``, ``fig8``, ``compare``, ``sensitivity``: the figures.
- ``report``: the Markdown report.
"""
