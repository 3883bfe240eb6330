"""Verification cost: `pomcp-jax verify` of a 50,000-rule file against RockSample(12,4) on
500 random contexts (the file tests/test_hostile_inputs.py checks), and the check every
planning command makes first (`check_before_planning`) on the shipped rule files.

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
    import domains
    from pomcp_jax.asp import compile_rules
    from pomcp_jax.asp.verify import check_before_planning

    for path, domain in (("rules/rocksample_paper.lp", domains.make("rocksample",
                                                                    layout="paper-12x4")),
                         ("rules/battery_paper.lp", domains.make("battery", length=35)),
                         ("rules/battery_authors.lp", domains.make("battery", length=75))):
        compiled = compile_rules(path, domain.signature, domain.num_actions)
        t0 = time.perf_counter()
        check_before_planning(compiled)
        print(f"check before planning, {path}: {time.perf_counter() - t0:.2f} s")


if __name__ == "__main__":
    main()
