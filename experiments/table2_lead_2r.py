"""Table II and Figs. 7-8: the lead compensator on the decoupled 2R joint.

Usage: python experiments/table2_lead_2r.py [--out DIR] [--jobs N]
"""

import sys

from decoupled.reproduction.experiment import main

if __name__ == "__main__":
    sys.exit(main(name="table2_lead_2r", description=__doc__.splitlines()[0],
                  tables=("table2_lead_2r",)))
