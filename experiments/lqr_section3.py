"""Section 3.3 and Figs. 11-14: LQR on the decoupled 2R and 3R joints.

Usage: python experiments/lqr_section3.py [--out DIR] [--jobs N]
"""

import sys

from decoupled.reproduction.experiment import main

if __name__ == "__main__":
    sys.exit(main(name="lqr_section3", description=__doc__.splitlines()[0],
                  tables=("section3_lqr_3r",), extras=("lqr_2r_section3",)))
