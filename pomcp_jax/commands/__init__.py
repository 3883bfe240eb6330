"""Subcommands of `pomcp-jax`, one module each (discovered by `pomcp_jax.cli`)."""
