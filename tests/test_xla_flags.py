"""The XLA option `import pomcp_jax` sets (whole while loops as single kernels on CPU)."""

import os
import warnings

import jax
import jax.numpy as jnp

import pomcp_jax  # noqa: F401  (sets the option in this process)
from pomcp_jax import xla_flags


def test_import_sets_the_option_for_this_process_and_its_workers():
    assert f"--{xla_flags.OPTION}" in os.environ["XLA_FLAGS"].split()


def test_the_option_is_appended_to_the_users_other_flags():
    env = {"XLA_FLAGS": "--xla_cpu_enable_fast_math=false"}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # this test process's backend is already up
        assert xla_flags.compile_whole_loops(env)
    assert env["XLA_FLAGS"] == f"--xla_cpu_enable_fast_math=false --{xla_flags.OPTION}"


def test_the_users_own_backend_extra_options_are_left_alone():
    mine = "--xla_backend_extra_options=xla_cpu_small_while_loop_byte_threshold=0"
    env = {"XLA_FLAGS": mine}
    assert not xla_flags.compile_whole_loops(env)
    assert env["XLA_FLAGS"] == mine


def test_importing_after_the_backend_started_warns():
    jax.block_until_ready(jnp.zeros(1))  # the backend is up in any case after this
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        xla_flags.compile_whole_loops({})
    assert any("imported after JAX started" in str(w.message) for w in caught)


def test_a_loop_touching_64_kb_per_iteration_compiles_to_one_kernel():
    # The body reads and writes 64 kB: above XLA's default threshold (1 kB), so without
    # the option the loop runs as per-iteration kernels and is not marked a small call.
    def body(carry):
        i, x = carry
        return i + 1, x * 0.5 + 1.0

    hlo = jax.jit(lambda x: jax.lax.while_loop(lambda c: c[0] < 10, body, (0, x))[1]).lower(
        jnp.zeros(16384)).compile().as_text()
    assert 'xla_cpu_small_call="true"' in hlo
