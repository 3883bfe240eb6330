"""Verification cost of a large rule file: `pomcp-jax verify` of a 50,000-rule file against
RockSample(12,4) on 500 random contexts (the file tests/test_hostile_inputs.py checks).

    python benchmarks/verify.py [--rules 50000] [--contexts 500]
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time

from pomcp_jax import cli


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rules", type=int, default=50_000)
    parser.add_argument("--contexts", type=int, default=500)
    args = parser.parse_args()
    lines = [f"sample(R) :- guess(R,V), V >= {(i * 7) % 100}, not sampled(R)." if i % 2 else
             f"check(R) :- guess(R,V), V <= {(i * 7) % 100}, dist(R,{i % 5})."
             for i in range(args.rules)]
    with tempfile.TemporaryDirectory() as folder:
        path = os.path.join(folder, "huge.lp")
        with open(path, "w") as f:
            f.write("\n".join(lines) + "\n")
        t0 = time.perf_counter()
        code = cli.main(["verify", path, "--domain", "rocksample", "--size", "12", "--rocks",
                         "4", "--random", str(args.contexts)])
        seconds = time.perf_counter() - t0
    print(f"{args.rules:,}-rule file, {args.contexts} contexts: {seconds:.1f} s wall "
          f"(exit {code}, load average {os.getloadavg()[0]:.1f})")


if __name__ == "__main__":
    main()
