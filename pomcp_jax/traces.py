"""Trace files: what the planner did, step by step, for the learner and the verifier.

A trace file is an uncompressed-zip `.npz` (numpy's own container) whose entry `meta.json`
says what it is, so a file is self-describing and a foreign one is recognised at once:

* `meta.json` (a uint8 array of UTF-8 JSON): `format` = "pomcp-jax-trace", `version` = 1,
  `domain`, `domain_params`, `signature` (entities, values, features, actions, derived),
  `action_names`, and `runs`: one entry per `trace` invocation appended (planner config,
  seed, first episode, episodes, library versions, wall time).
* per episode (leading axis E): `episode/run` int32 (index into `runs`), `episode/index`
  int32 (episode number within its run's seed), `episode/discounted_return`,
  `episode/undiscounted_return` float64, `episode/steps` int32.
* per step, all episodes concatenated (leading axis S = sum of steps): `step/episode`
  int32 (row of the episode arrays), `step/t` int32, `step/action` int32,
  `step/observation` int32, `step/reward` float32, `feature/<name>` (the root features,
  shapes [S, ...] as `Domain.features`), `state/<field>` (the real state before the step,
  hidden fields included: labellers must read only the observable ones).

Steps are stored flat rather than padded to [E, T] so that files hold only real steps.
Writes go to a temporary file in the same directory and are moved over the target with
`os.replace`, so an interrupted `trace --append` leaves the old file intact.
"""

from __future__ import annotations

import dataclasses
import io
import json
import os
import tempfile
import zipfile
from typing import Any

import numpy as np

FORMAT = "pomcp-jax-trace"
VERSION = 1

_EPISODE = ("run", "index", "discounted_return", "undiscounted_return", "steps")
_STEP = ("episode", "t", "action", "observation", "reward")


@dataclasses.dataclass(frozen=True)
class Traces:
    """The contents of a trace file (numpy arrays; E episodes, S steps in all).

    Attributes:
      meta: the JSON metadata (see module docstring).
      episodes: name -> [E] arrays (run, index, discounted_return, undiscounted_return, steps).
      steps: name -> [S] arrays (episode, t, action, observation, reward).
      features: feature name -> [S, ...] root features.
      states: state field -> [S, ...] real states before each step.
    """

    meta: dict
    episodes: dict[str, np.ndarray]
    steps: dict[str, np.ndarray]
    features: dict[str, np.ndarray]
    states: dict[str, np.ndarray]

    @property
    def num_episodes(self) -> int:
        return int(self.episodes["steps"].shape[0])

    @property
    def num_steps(self) -> int:
        return int(self.steps["action"].shape[0])

    @property
    def domain(self) -> str:
        return self.meta["domain"]

    def select_episodes(self, keep: np.ndarray) -> Traces:
        """The traces of the episodes where `keep` (bool[E]) holds, renumbered."""
        keep = np.asarray(keep, bool)
        new_index = np.cumsum(keep) - 1
        step_keep = keep[self.steps["episode"]]
        steps = {k: v[step_keep] for k, v in self.steps.items()}
        steps["episode"] = new_index[steps["episode"]].astype(np.int32)
        return Traces(self.meta, {k: v[keep] for k, v in self.episodes.items()}, steps,
                      {k: v[step_keep] for k, v in self.features.items()},
                      {k: v[step_keep] for k, v in self.states.items()})

    def first_episodes(self, n: int) -> Traces:
        """Episodes 0 .. n-1 of a single recording (one run from episode 0), as a recording
        of n episodes would hold them: episode i of a seed plays the same whatever the
        number played (`episode.episode_key`), so they need not be played again."""
        runs = self.meta["runs"]
        if len(runs) != 1 or runs[0]["first_episode"] != 0 or not 0 < n <= self.num_episodes:
            raise ValueError(f"cannot take the first {n} episodes of {len(runs)} run(s) and "
                             f"{self.num_episodes} episodes: one recording from episode 0, "
                             f"of at least {n} episodes, is needed")
        run = {**runs[0], "episodes": n, "wall_s": None,
               "taken_from": f"the first {n} of {self.num_episodes} episodes"}
        kept = self.select_episodes(self.episodes["index"] < n)
        return dataclasses.replace(kept, meta={**self.meta, "runs": [run]})


def signature_json(signature) -> dict | None:
    """A JSON view of a `Signature` (compared on append; enough to rebuild it)."""
    if signature is None:
        return None
    return json.loads(json.dumps(dataclasses.asdict(signature)))


def domain_meta(domain) -> dict:
    params = {f.name: getattr(domain, f.name) for f in dataclasses.fields(domain)}
    return {"domain": domain.name, "domain_params": json.loads(json.dumps(params, default=str)),
            "signature": signature_json(domain.signature),
            "action_names": list(domain.action_names)}


def from_evaluation(evaluation, wall_s: float | None = None) -> Traces:
    """The trace of an `Evaluation` run with `record_features=True`."""
    r = evaluation.results
    if not r.features:
        raise ValueError("the evaluation has no recorded features (record_features=False)")
    n = int(r.steps.shape[0])
    steps = np.asarray(r.steps)
    t_max = np.asarray(r.actions).shape[1]
    live = np.arange(t_max)[None, :] < steps[:, None]  # [E, T]
    episode = np.broadcast_to(np.arange(n)[:, None], live.shape)[live]
    t = np.broadcast_to(np.arange(t_max)[None, :], live.shape)[live]
    state_fields = _state_dict(r.states)
    run = {"config": evaluation.config.describe(), "seed": evaluation.seed,
           "first_episode": 0, "episodes": n, "wall_s": wall_s}
    from pomcp_jax.evaluate import versions

    run["versions"] = versions()
    meta = {"format": FORMAT, "version": VERSION, **domain_meta(evaluation.domain),
            "runs": [run]}
    return Traces(
        meta=meta,
        episodes={"run": np.zeros(n, np.int32), "index": np.arange(n, dtype=np.int32),
                  "discounted_return": np.asarray(r.discounted_return, np.float64),
                  "undiscounted_return": np.asarray(r.undiscounted_return, np.float64),
                  "steps": steps.astype(np.int32)},
        steps={"episode": episode.astype(np.int32), "t": t.astype(np.int32),
               "action": np.asarray(r.actions)[live].astype(np.int32),
               "observation": np.asarray(r.observations)[live].astype(np.int32),
               "reward": np.asarray(r.rewards)[live].astype(np.float32)},
        features={k: np.asarray(v)[live] for k, v in r.features.items()},
        states={k: np.asarray(v)[live] for k, v in state_fields.items()})


@dataclasses.dataclass(frozen=True)
class Recording:
    """The outcome of `record`: what the file holds now, and this run's evaluation."""

    traces: Traces
    evaluation: Any  # pomcp_jax.evaluate.Evaluation
    wall_s: float


def record(domain, config, path: str | os.PathLike, *, seed: int, episodes: int,
           batch: int | None = None, workers: int = 1, lanes: int | None = None,
           progress: bool = True, append: bool = False) -> Recording:
    """Plays `episodes` episodes of `domain` with `config` and writes their trace to `path`
    (atomically; with `append`, after the episodes already there).

    Raises ValueError for a domain without a feature map or, before playing, an existing
    file `append` cannot extend.
    """
    import time

    from pomcp_jax.evaluate import evaluate

    if domain.signature is None:
        raise ValueError(f"domain {domain.name!r} has no feature map: nothing to trace")
    if append and os.path.exists(path):
        load_traces(path)  # fail before playing if the file is unusable
    config = dataclasses.replace(config, record_features=True)
    t0 = time.time()
    evaluation = evaluate(domain, config, seed=seed, episodes=episodes, batch=batch,
                          workers=workers, lanes=lanes, progress=progress)
    wall = time.time() - t0
    traces = save_traces(from_evaluation(evaluation, wall_s=wall), path, append=append)
    return Recording(traces=traces, evaluation=evaluation, wall_s=wall)


def domain_of(traces: Traces, name: str | None = None):
    """The domain a trace file was recorded on, rebuilt from its recorded parameters.

    `name` builds it with that domain (registered or `package.module:factory`): a plugin's
    traces record its domain's name only. Raises ValueError when the domain built is not
    the one the traces hold."""
    import domains

    name = name or traces.domain
    recorded = dict(traces.meta["domain_params"])
    if "num_rocks" in recorded:
        recorded["rocks"] = recorded.pop("num_rocks")
    params = {k: v for k, v in recorded.items()
              if k in domains.option_names(name) and v is not None}
    if traces.domain == "rocksample" and params.get("layout"):
        params = {"layout": params["layout"]}
    domain = domains.make(name, **params)
    if domain.name != traces.domain:
        raise ValueError(f"domain {name} but the traces hold {traces.domain}")
    return domain


def _state_dict(states: Any) -> dict[str, np.ndarray]:
    if isinstance(states, dict):
        return dict(states)
    return {f.name: getattr(states, f.name) for f in dataclasses.fields(states)}


def concat(a: Traces, b: Traces, source: str = "") -> Traces:
    """`a` then `b` (same domain, parameters and signature, else a ValueError)."""
    for key in ("domain", "domain_params", "signature"):
        if a.meta.get(key) != b.meta.get(key):
            raise ValueError(f"{source}: cannot append: the file's {key} "
                             f"{a.meta.get(key)!r} differs from {b.meta.get(key)!r}")
    if set(a.features) != set(b.features) or set(a.states) != set(b.states):
        raise ValueError(f"{source}: cannot append: feature or state fields differ")
    runs = a.meta["runs"] + b.meta["runs"]
    episodes = dict(b.episodes)
    episodes["run"] = b.episodes["run"] + len(a.meta["runs"])
    steps = dict(b.steps)
    steps["episode"] = b.steps["episode"] + a.num_episodes
    cat = lambda x, y: {k: np.concatenate([x[k], y[k]]) for k in x}
    return Traces({**a.meta, "runs": runs}, cat(a.episodes, episodes), cat(a.steps, steps),
                  cat(a.features, b.features), cat(a.states, b.states))


def save_traces(traces: Traces, path: str | os.PathLike, append: bool = False) -> Traces:
    """Writes `traces` to `path` atomically; with `append`, after the file's own traces.

    Returns what the file now holds.
    """
    path = os.fspath(path)
    if append and os.path.exists(path):
        traces = concat(load_traces(path), traces, source=path)
    arrays = {"meta.json": np.frombuffer(json.dumps(traces.meta).encode(), np.uint8)}
    for group, table in (("episode", traces.episodes), ("step", traces.steps),
                         ("feature", traces.features), ("state", traces.states)):
        for k, v in table.items():
            arrays[f"{group}/{k}"] = np.ascontiguousarray(v)
    save_npz_atomically(path, arrays, ".trace-")
    return traces


def save_npz_atomically(path: str, arrays: dict[str, np.ndarray], prefix: str) -> None:
    """`np.savez(path, **arrays)` through a temporary file (named `prefix`...) in the same
    directory, moved over `path` once complete: a reader never sees half a file."""
    directory = os.path.dirname(os.path.abspath(path))
    os.makedirs(directory, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=prefix, suffix=".npz.tmp", dir=directory)
    try:
        with os.fdopen(fd, "wb") as f:
            np.savez(f, **arrays)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


def recorded_episodes(path: str | os.PathLike) -> int | None:
    """The number of episodes of a trace file that holds one recording from episode 0
    (what `Traces.first_episodes` can cut), read from its metadata alone; None for any
    other file, readable or not."""
    try:
        with zipfile.ZipFile(path) as archive, archive.open("meta.json.npy") as entry:
            meta = json.loads(np.lib.format.read_array(entry).tobytes().decode())
        (run,) = meta["runs"]
        return int(run["episodes"]) if run["first_episode"] == 0 else None
    except (OSError, KeyError, TypeError, ValueError, zipfile.BadZipFile):
        return None


def load_traces(path: str | os.PathLike) -> Traces:
    """Reads a trace file; any problem is one ValueError naming the file and the problem."""
    path = os.fspath(path)
    if not os.path.exists(path):
        raise ValueError(f"trace file {path} does not exist")
    try:
        with open(path, "rb") as f:
            data = f.read()
        archive = zipfile.ZipFile(io.BytesIO(data))
        bad = archive.testzip()
        if bad is not None:
            raise ValueError(f"entry {bad} is corrupt")
        names = {n[:-4] for n in archive.namelist() if n.endswith(".npy")}
        if "meta.json" not in names:
            raise ValueError("no meta.json entry: not a pomcp-jax trace file")
        npz = np.load(io.BytesIO(data), allow_pickle=False)
        meta = json.loads(npz["meta.json"].tobytes().decode())
        if not isinstance(meta, dict) or meta.get("format") != FORMAT:
            raise ValueError(f"format is {meta.get('format') if isinstance(meta, dict) else meta!r}"
                             f", not {FORMAT!r}")
        if meta.get("version") != VERSION:
            raise ValueError(f"format version {meta.get('version')!r} is not supported "
                             f"(this library reads version {VERSION})")
        groups: dict[str, dict[str, np.ndarray]] = {"episode": {}, "step": {}, "feature": {},
                                                    "state": {}}
        for name in names - {"meta.json"}:
            group, _, field = name.partition("/")
            if group not in groups or not field:
                raise ValueError(f"unexpected entry {name!r}")
            groups[group][field] = npz[name]
    except ValueError as error:
        raise ValueError(f"trace file {path}: {error}") from None
    except (zipfile.BadZipFile, EOFError, OSError, KeyError, UnicodeDecodeError) as error:
        raise ValueError(f"trace file {path}: corrupt or truncated ({type(error).__name__}: "
                         f"{error})") from None
    traces = Traces(meta, groups["episode"], groups["step"], groups["feature"],
                    groups["state"])
    _check(traces, path)
    return traces


def _check(traces: Traces, path: str) -> None:
    def problem(message: str) -> ValueError:
        return ValueError(f"trace file {path}: {message}")

    for name in _EPISODE:
        if name not in traces.episodes:
            raise problem(f"missing episode/{name}")
    for name in _STEP:
        if name not in traces.steps:
            raise problem(f"missing step/{name}")
    e, s = traces.num_episodes, traces.num_steps
    for group, table, n in (("episode", traces.episodes, e), ("step", traces.steps, s),
                            ("feature", traces.features, s), ("state", traces.states, s)):
        for k, v in table.items():
            if v.ndim == 0 or v.shape[0] != n:
                raise problem(f"{group}/{k} has {v.shape[0] if v.ndim else 0} rows, "
                              f"expected {n}")
    if int(traces.episodes["steps"].sum()) != s:
        raise problem(f"episode step counts sum to {int(traces.episodes['steps'].sum())}, "
                      f"but there are {s} steps")
    if s and (traces.steps["episode"].min() < 0 or traces.steps["episode"].max() >= e):
        raise problem("step/episode points outside the episodes")
    runs = traces.meta.get("runs")
    if not isinstance(runs, list) or (e and traces.episodes["run"].max() >= len(runs)):
        raise problem("episode/run points outside meta.runs")
    sig = traces.meta.get("signature")
    if sig:
        missing = {p["name"] for p in sig["features"]} - set(traces.features)
        if missing:
            raise problem(f"missing features {', '.join(sorted(missing))}")


def episode_steps(traces: Traces) -> list[np.ndarray]:
    """For each episode, the indices of its steps in order (int64[steps_e])."""
    order = np.lexsort((traces.steps["t"], traces.steps["episode"]))
    bounds = np.cumsum(traces.episodes["steps"])[:-1]
    return np.split(order, bounds)


def trace_contexts(path: str | os.PathLike, signature, domain: str | None = None
                   ) -> dict[str, np.ndarray]:
    """The distinct root-feature contexts of a trace file (leading axis U), for
    `pomcp-jax verify --traces`: every context the planner met, once. The file must hold
    `domain` (if given) and features of the signature's shapes (e.g. the same number of
    rocks), else a ValueError says what differs."""
    traces = load_traces(path)
    if domain is not None and traces.domain != domain:
        raise ValueError(f"trace file {path} holds {traces.domain}, not {domain}")
    sizes = dict(signature.entities)
    cols = []
    for p in signature.features:
        if p.name not in traces.features:
            raise ValueError(f"trace file {path} has no feature {p.name!r}")
        x = np.asarray(traces.features[p.name])
        want = tuple(sizes[d] for d in p.args)
        if x.shape[1:] != want:
            raise ValueError(f"trace file {path}: feature {p.name} has shape {x.shape[1:]}, "
                             f"the domain's is {want} (other domain options?)")
        cols.append(x.reshape(len(x), -1).astype(np.int64))
    _, first = np.unique(np.concatenate(cols, axis=1), axis=0, return_index=True)
    first = np.sort(first)
    return {p.name: np.asarray(traces.features[p.name])[first] for p in signature.features}
