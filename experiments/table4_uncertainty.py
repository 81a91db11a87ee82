"""Table IV and Figs. 16-19: MRAC and LQR with the inertia 25 % above the design value.

Usage: python experiments/table4_uncertainty.py [--out DIR] [--jobs N]
"""

import sys

from decoupled.reproduction.experiment import main

if __name__ == "__main__":
    sys.exit(main(name="table4_uncertainty", description=__doc__.splitlines()[0],
                  tables=("table4_uncertainty",)))
