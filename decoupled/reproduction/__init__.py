"""Reproducing the paper: its experiments as rows, figures, and the report."""
