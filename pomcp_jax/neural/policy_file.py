"""Policy files: a trained policy network and what it was trained on, as one `.npz`.

Like a trace file, an uncompressed-zip `.npz` whose entry `meta.json` (UTF-8 JSON as uint8)
says what it is: `format` = "pomcp-jax-policy", `version` = 1, `domain`, `domain_params`
and `signature` of the training traces, `structure` (the predicates and action atoms the
network reads and writes, see `layout.structure`), `scales` (the input divisors), `hidden`
(the layer width) and `training` (selection, sizes, accuracies, epochs, seconds, versions).
Each parameter is an entry `param/<path>`, `<path>` the pytree path of `network.init_params`
(e.g. `param/['context'][0]['w']`). Any problem reading one is a single ValueError that
names the file and the problem.
"""

from __future__ import annotations

import io
import json
import os
import zipfile

import jax
import numpy as np

from pomcp_jax.domain import Signature
from pomcp_jax.neural.layout import FeatureLayout, feature_layout, structure
from pomcp_jax.neural.network import Params, init_params
from pomcp_jax.traces import save_npz_atomically

FORMAT = "pomcp-jax-policy"
VERSION = 1


def save_policy(path: str | os.PathLike, params: Params, meta: dict) -> None:
    """Writes `params` and `meta` (without format and version) to `path` atomically."""
    path = os.fspath(path)
    arrays = {"meta.json": np.frombuffer(
        json.dumps({"format": FORMAT, "version": VERSION, **meta}).encode(), np.uint8)}
    for leaf_path, leaf in jax.tree_util.tree_flatten_with_path(params)[0]:
        arrays["param/" + jax.tree_util.keystr(leaf_path)] = np.asarray(leaf, np.float32)
    save_npz_atomically(path, arrays, ".policy-")


def load_policy(path: str | os.PathLike, domain: str, signature: Signature,
                num_actions: int) -> tuple[Params, FeatureLayout, dict]:
    """(params, the layout for `signature`, meta) of the policy file at `path`.

    The file must hold a policy of `domain` whose structure equals `signature`'s (entity
    counts and value ranges may differ); else a ValueError names the file and what differs.
    """
    path = os.fspath(path)
    try:
        meta, arrays = _read(path)
        if meta.get("domain") != domain:
            raise ValueError(f"it is a policy for {meta.get('domain')!r}, not {domain!r}")
        if meta.get("structure") != structure(signature):
            raise ValueError("its features or actions differ from the domain's (a policy "
                             "trained on another feature map)")
        scales, hidden = meta.get("scales"), meta.get("hidden")
        if not isinstance(scales, dict) or not isinstance(hidden, int) or hidden < 1:
            raise ValueError("meta.json lacks valid scales or hidden")
        layout = feature_layout(signature, num_actions, scales)
        template = jax.eval_shape(lambda: init_params(jax.random.key(0), layout, hidden))
        leaves, treedef = jax.tree_util.tree_flatten_with_path(template)
        names = ["param/" + jax.tree_util.keystr(p) for p, _ in leaves]
        if set(names) != set(arrays):
            raise ValueError("its parameters are not those of the network it describes")
        for name, (_, leaf) in zip(names, leaves):
            if arrays[name].shape != leaf.shape or not np.isfinite(arrays[name]).all():
                raise ValueError(f"parameter {name} has shape {arrays[name].shape} (expected "
                                 f"{leaf.shape}) or non-finite values")
    except (KeyError, TypeError) as error:
        raise ValueError(f"policy file {path}: malformed meta.json ({error})") from None
    except ValueError as error:
        raise ValueError(f"policy file {path}: {error}") from None
    params = jax.tree_util.tree_unflatten(treedef, [arrays[n] for n in names])
    return params, layout, meta


def _read(path: str) -> tuple[dict, dict[str, np.ndarray]]:
    """(meta, param entries) of a policy file; ValueError for a file that is not one."""
    if not os.path.exists(path):
        raise ValueError("does not exist")
    try:
        with open(path, "rb") as f:
            data = f.read()
        archive = zipfile.ZipFile(io.BytesIO(data))
        if archive.testzip() is not None:
            raise ValueError("an entry is corrupt")
        npz = np.load(io.BytesIO(data), allow_pickle=False)
        if "meta.json" not in npz.files:
            raise ValueError("no meta.json entry: not a pomcp-jax policy file")
        meta = json.loads(npz["meta.json"].tobytes().decode())
        if not isinstance(meta, dict) or meta.get("format") != FORMAT:
            found = meta.get("format") if isinstance(meta, dict) else meta
            raise ValueError(f"format is {found!r}, not {FORMAT!r}")
        if meta.get("version") != VERSION:
            raise ValueError(f"format version {meta.get('version')!r} is not supported "
                             f"(this library reads version {VERSION})")
        arrays = {n: npz[n] for n in npz.files if n.startswith("param/")}
    except (zipfile.BadZipFile, EOFError, OSError, UnicodeDecodeError,
            json.JSONDecodeError) as error:
        raise ValueError(f"corrupt or truncated ({type(error).__name__}: {error})") from None
    return meta, arrays
