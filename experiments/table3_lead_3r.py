"""Table III and Figs. 9-10: the lead compensator on the decoupled 3R joint.

Usage: python experiments/table3_lead_3r.py [--out DIR] [--jobs N]
"""

import sys

from decoupled.reproduction.experiment import main

if __name__ == "__main__":
    sys.exit(main(name="table3_lead_3r", description=__doc__.splitlines()[0],
                  tables=("table3_lead_3r",)))
