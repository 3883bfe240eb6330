"""Studies: one TOML file that names several sweep configs, run one after the other.

A sweep config describes one domain (its options are the grid's columns), so a table that
spans domains -- the rule prior's form x scope on Battery *and* RockSample -- is a study:

    [study]
    name = "prior_forms"
    description = "..."
    parts = ["prior_forms_battery.toml", "prior_forms_rocksample.toml"]

Each part is a complete sweep config (its own [quick] preset, its own results CSV), found
relative to the study file. `pomcp-jax sweep STUDY.toml` runs every part, resumably; the
study adds no settings of its own, so a part run alone writes the same rows.
"""

from __future__ import annotations

import os
import tomllib

STUDY_KEYS = ("name", "description", "parts")


def parts(path: str) -> list[str] | None:
    """The sweep configs a study file at `path` names (paths resolved against its folder),
    or None when the file is a plain sweep config.

    Raises ValueError with one line (naming the file) for a malformed study.
    """
    try:
        with open(path, "rb") as f:
            raw = tomllib.load(f)
    except (FileNotFoundError, tomllib.TOMLDecodeError):
        return None  # the sweep loader reports it, with the same words as for any config
    if "study" not in raw:
        return None
    study = raw["study"]
    if not isinstance(study, dict) or set(raw) != {"study"}:
        raise ValueError(f"{path}: a study holds one [study] table and nothing else; "
                         "put settings in its parts")
    unknown = sorted(set(study) - set(STUDY_KEYS))
    if unknown:
        raise ValueError(f"{path}: unknown key in [study]: {', '.join(unknown)} "
                         f"(allowed: {', '.join(STUDY_KEYS)})")
    names = study.get("parts")
    if not isinstance(names, list) or not names or not all(isinstance(n, str) for n in names):
        raise ValueError(f"{path}: [study] parts must be a non-empty list of sweep config "
                         "files")
    here = os.path.dirname(path)
    found = [os.path.join(here, name) for name in names]
    for name, part in zip(names, found):
        if not os.path.isfile(part):
            raise ValueError(f"{path}: part {name!r} not found (looked for {part})")
        if parts(part) is not None:
            raise ValueError(f"{path}: part {name!r} is itself a study; list its parts")
    if len(set(map(os.path.realpath, found))) != len(found):
        raise ValueError(f"{path}: a part is listed twice")
    return found
