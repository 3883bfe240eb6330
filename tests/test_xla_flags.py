"""The XLA options `import pomcp_jax` sets (whole while loops as single functions on CPU,
with no library reductions called out of them)."""

import os
import warnings

import jax
import jax.numpy as jnp
import numpy as np

import pomcp_jax  # noqa: F401  (sets the options in this process)
from pomcp_jax import xla_flags

BOTH = (xla_flags.WHOLE_LOOPS, xla_flags.NO_LIBRARY_REDUCE)


def test_import_sets_the_options_for_this_process_and_its_workers():
    assert {f"--{o}" for o in xla_flags.options()} <= set(os.environ["XLA_FLAGS"].split())


def test_a_jaxlib_without_the_library_reduction_flag_is_not_passed_it():
    # an XLA aborts the process on a flag it does not know
    assert xla_flags.options("0.8.0") == (xla_flags.WHOLE_LOOPS,)
    assert xla_flags.options("0.8.1") == BOTH
    assert xla_flags.options("0.10.2") == BOTH
    assert xla_flags.options("0.10.0.dev20260101") == BOTH


def test_the_options_are_appended_to_the_users_other_flags():
    env = {"XLA_FLAGS": "--xla_cpu_enable_fast_math=false"}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # this test process's backend is already up
        assert xla_flags.set_options(env, "0.10.2") == BOTH
    assert env["XLA_FLAGS"] == ("--xla_cpu_enable_fast_math=false "
                                + " ".join(f"--{o}" for o in BOTH))


def test_the_users_own_setting_of_a_flag_is_left_alone():
    mine = ("--xla_backend_extra_options=xla_cpu_small_while_loop_byte_threshold=0 "
            "--xla_cpu_experimental_ynn_fusion_type=reduce")
    env = {"XLA_FLAGS": mine}
    assert xla_flags.set_options(env, "0.10.2") == ()
    assert env["XLA_FLAGS"] == mine


def test_importing_after_the_backend_started_warns():
    jax.block_until_ready(jnp.zeros(1))  # the backend is up in any case after this
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        xla_flags.set_options({})
    assert any("imported after JAX started" in str(w.message) for w in caught)


def _loop_hlo(body, x) -> str:
    return jax.jit(lambda x: jax.lax.while_loop(lambda c: c[0] < 10, body, (0, x))[1]).lower(
        x).compile().as_text()


def test_a_loop_touching_64_kb_per_iteration_compiles_to_one_kernel():
    # The body reads and writes 64 kB: above XLA's default threshold (1 kB), so without
    # the options the loop runs as per-iteration kernels and is not marked a small call.
    hlo = _loop_hlo(lambda c: (c[0] + 1, c[1] * 0.5 + 1.0), jnp.zeros(16384))
    assert 'xla_cpu_small_call="true"' in hlo


def test_a_layer_as_a_product_and_a_sum_stays_inside_the_loop():
    # A policy network's layer over 11 entities at width 24 (`neural.network._dense`):
    # 6,336 products, which jaxlib >= 0.8.1 hands to a library fusion unless told not to.
    w = jnp.asarray(np.random.default_rng(0).normal(size=(24, 24)), jnp.float32)
    hlo = _loop_hlo(lambda c: (c[0] + 1, jnp.tanh((c[1][:, :, None] * w).sum(axis=1))),
                    jnp.ones((11, 24)))
    assert "kind=kCustom" not in hlo
    assert 'xla_cpu_small_call="true"' in hlo
