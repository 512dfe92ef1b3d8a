"""Cold single calls in fresh processes against a bare numpy + scipy.integrate import
(eulag.tools.cold_calls; `eulag bench --only cold` writes the same table into its summary).

    python benchmarks/cold_calls.py [--repeat N]
"""
import argparse

from eulag.tools import cold_calls

parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
parser.add_argument("--repeat", type=int, default=7, help="fresh processes per row (default 7)")
print("\n".join(cold_calls.table(cold_calls.measure(parser.parse_args().repeat))))
