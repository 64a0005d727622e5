#!/usr/bin/env python3
"""The smallest brought guidance: flies the run's reference profile open loop.

    cosim run --clock lockstep --guidance-exec "python3 examples/python/open_loop.py"

gives the same trajectory.csv, byte for byte, as `cosim run --clock lockstep --mode
unguided` of the same scenario.
"""

import sys
from pathlib import Path

try:
    import pmpc_guidance  # noqa: F401  (installed: pip install sdk/python)
except ImportError:  # run from a checkout: the SDK beside the examples
    sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "sdk" / "python"))

from pmpc_guidance import Reference, Run, RunError, run

try:
    ref = Reference.load(Run.from_env().out)
except (RunError, OSError, KeyError, ValueError) as e:
    print(f"guidance: cannot read the run's reference.json: {e}", file=sys.stderr)
    sys.exit(2)

run(lambda state: ref.profile, target=ref.target)
