"""`pomcp-jax train-policy`: fit a policy network to a trace file's selected steps.

The steps are those `pomcp-jax learn` learns rules from (the same `--select`, `--quantile`,
`--fraction`, `--seed`); the network and its training are `pomcp_jax.neural`'s. The policy
file then plans with `--tree-knowledge policy --policy FILE`.
"""

from __future__ import annotations

import argparse

from pomcp_jax.commands._common import check_output

HELP = ("train a policy network (optax) on the steps the rule learner gets from a trace "
        "file, the neural baseline of --tree-knowledge policy")


def add_arguments(parser: argparse.ArgumentParser) -> None:
    from pomcp_jax.commands._common import add_domain_arguments
    from pomcp_jax.neural.train import TrainOptions

    defaults = TrainOptions()
    add_domain_arguments(parser, required=False)
    parser.add_argument("--traces", required=True, help="trace file from `pomcp-jax trace`")
    parser.add_argument("--out", required=True, help="the policy file (.npz) to write")
    parser.add_argument("--select", default="above-mean",
                        choices=("above-mean", "below-mean", "all"))
    parser.add_argument("--quantile", type=float, help="keep episodes >= this return quantile")
    parser.add_argument("--fraction", type=float, default=1.0, help="share of steps kept")
    parser.add_argument("--seed", type=int, default=0,
                        help="seed of --fraction, the initialisation and the split (0)")
    parser.add_argument("--hidden", type=int, default=defaults.hidden,
                        help="layer width (%(default)s)")
    parser.add_argument("--learning-rate", type=float, default=defaults.learning_rate,
                        help="AdamW's (%(default)s)")
    parser.add_argument("--weight-decay", type=float, default=defaults.weight_decay,
                        help="AdamW's (%(default)s)")
    parser.add_argument("--epochs", type=int, default=defaults.max_epochs,
                        help="epochs at most (%(default)s)")
    parser.add_argument("--patience", type=int, default=defaults.patience,
                        help="stop after this many epochs without a better held-out loss "
                             "(%(default)s)")
    parser.add_argument("--json", help="also write the training report as JSON")


def main(args: argparse.Namespace) -> int:
    from pomcp_jax.commands._common import write_json
    from pomcp_jax.neural import TrainOptions, train_policy_file

    check_output(args.out, "--out")
    options = TrainOptions(hidden=args.hidden, learning_rate=args.learning_rate,
                           weight_decay=args.weight_decay, max_epochs=args.epochs,
                           patience=args.patience, seed=args.seed)
    trained = train_policy_file(args.traces, args.out, args.select, args.quantile,
                                args.fraction, args.seed, options, args.domain)
    i = trained.info
    print(f"{args.traces}: {i['episodes']} episodes, kept {i['episodes_kept']} "
          f"({i['selection']}), {i['steps']} steps ({i['train_steps']} train, "
          f"{i['held_out_steps']} held out); {i['epochs']} epochs (best {i['best_epoch']}); "
          f"accuracy {100 * i['train_accuracy']:.1f} % train, "
          f"{100 * i['held_out_accuracy']:.1f} % held out; {i['seconds']:.1f} s; "
          f"wrote {args.out}")
    if args.json:
        write_json(args.json, trained.info)
    return 0
