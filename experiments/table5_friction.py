"""Table V and Figs. 20-25: twisting, LQR and MRAC with friction and inertia error.

Usage: python experiments/table5_friction.py [--out DIR] [--jobs N]
"""

import sys

from decoupled.reproduction.experiment import main
from decoupled.reproduction.runner import table5_extras

if __name__ == "__main__":
    sys.exit(main(name="table5_friction", description=__doc__.splitlines()[0],
                  tables=("table5_friction",), extras=table5_extras()))
