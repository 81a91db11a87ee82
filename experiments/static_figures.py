"""Figs. 5, 6 and 15: the bang-bang profile, the lead loop's Bode plot, the friction curve.

Usage: python experiments/static_figures.py [--out DIR] [--jobs N]
"""

import sys

from decoupled.reproduction.experiment import main

if __name__ == "__main__":
    sys.exit(main(name="static_figures", description=__doc__.splitlines()[0],
                  figures=("figure_profile", "figure_bode", "figure_friction")))
