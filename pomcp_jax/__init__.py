"""pomcp-jax: batch POMCP in JAX, guided by ASP rules learned from its own executions."""

__version__ = "0.1.0"
