"""Table V and Figs. 20-25: twisting, LQR and MRAC with friction and inertia error.

Usage: python experiments/table5_friction.py [--out DIR] [--jobs N]
"""

import sys

from decoupled.reproduction.experiment import main

if __name__ == "__main__":
    sys.exit(main(name="table5_friction", description=__doc__.splitlines()[0],
                  tables=("table5_friction",), extras=(
        "friction_as_printed", "twisting_euler_2r", "twisting_euler_3r", "twisting_rk3_2r_1e-05",
        "twisting_rk3_2r_1e-07", "twisting_rk3_3r_1e-05", "twisting_rk3_3r_1e-07")))
