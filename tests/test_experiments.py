"""experiments/README.md against the experiment configs.

The README's table "The experiments" (and the table of the shared sweep settings) is
parsed and compared with what hydra composes from sombrero_jax/conf/experiment/, so
that the documentation fails a test as soon as it drifts from the configs.
"""

from __future__ import annotations

import math
import re
from pathlib import Path

import pytest
from omegaconf import ListConfig, OmegaConf

import sombrero_jax
from sombrero_jax import load_config
from sombrero_jax.app.schema import dotted_items

ROOT = Path(__file__).resolve().parents[1]
README = ROOT / "experiments" / "README.md"
RUN_ALL = ROOT / "experiments" / "run_all.sh"
CONF = Path(sombrero_jax.__file__).resolve().parent / "conf"
EXPERIMENTS = CONF / "experiment"
SHARED = "_reoptimise"
CASES = ("direct", "jga")


# --- the README's tables ------------------------------------------------------


def _table(heading: str, first_column: str) -> list[dict[str, str]]:
    """The markdown table under `heading` whose first header cell is `first_column`."""
    text = README.read_text()
    start = text.index(heading)
    lines = text[start:].splitlines()
    rows, header = [], None
    for line in lines[1:]:
        if not line.startswith("|"):
            if header is not None:
                break
            continue
        cells = [c.strip() for c in re.split(r"(?<!\\)\|", line.strip())[1:-1]]
        if header is None:
            if cells[0] == first_column:
                header = cells
            continue
        if set(cells[0]) <= set("-: "):
            continue
        rows.append(dict(zip(header, cells)))
    assert header is not None, f"no table with first column {first_column!r} under {heading!r}"
    return rows


def _strip(s: str) -> str:
    return s.replace("`", "").strip()


def _assignments(cell: str) -> dict[str, list[str]]:
    """'`a.b` = 1, 2; `c` = x' -> {'a.b': ['1', '2'], 'c': ['x']}; '-' -> {}."""
    cell = _strip(cell)
    if cell in ("", "-"):
        return {}
    out = {}
    for part in cell.split(";"):
        key, _, values = part.partition("=")
        assert _, f"cannot read {part!r} (expected `key` = v1, v2, ...)"
        # a bracketed list (`[a, b]`) is one value
        out[key.strip()] = [v.strip() for v in re.split(r",(?![^\[]*\])", values)]
    return out


def _same(documented: str, actual) -> bool:
    """A documented value (text) against a config value."""
    if actual is None:
        return documented in ("null", "None")
    if isinstance(actual, bool):
        return documented.lower() == str(actual).lower()
    if isinstance(actual, (list, ListConfig)):
        return documented == "[" + ", ".join(str(a) for a in actual) + "]"
    try:
        return math.isclose(float(documented), float(actual), rel_tol=0, abs_tol=1e-12)
    except (TypeError, ValueError):
        return documented == str(actual)


EXPERIMENT_ROWS = {_strip(r["experiment"]): r for r in _table("## The experiments", "experiment")}
SHARED_ROWS = {_strip(r["setting"]): r for r in _table("### Shared settings", "setting")}


# --- the configs ---------------------------------------------------------------


def _experiment_files() -> list[str]:
    return sorted(p.stem for p in EXPERIMENTS.glob("*.yaml") if not p.stem.startswith("_"))


def _yaml(name: str) -> dict:
    return OmegaConf.to_container(OmegaConf.load(EXPERIMENTS / f"{name}.yaml"), resolve=False)


def _own_settings(name: str) -> dict:
    """The values a config file sets itself (not its defaults list, not the hydra node)."""
    d = _yaml(name)
    d.pop("defaults", None)
    d.pop("hydra", None)
    return dotted_items(d)


def _includes_shared(name: str) -> bool:
    return SHARED in [str(x) for x in _yaml(name).get("defaults", [])]


def _sweeper_params(name: str) -> dict[str, list[str]]:
    """hydra.sweeper.params of the composed experiment (what `-m` sweeps over)."""
    from hydra import compose, initialize_config_dir
    from hydra.core.global_hydra import GlobalHydra

    load_config(None, [])  # registers the structured schema with hydra's ConfigStore

    def run():
        cfg = compose(
            config_name="config", overrides=[f"+experiment={name}"], return_hydra_config=True
        )
        params = cfg.hydra.sweeper.params
        params = OmegaConf.to_container(params, resolve=False) if params is not None else {}
        return {k: [v.strip() for v in str(vals).split(",")] for k, vals in params.items()}

    if GlobalHydra.instance().is_initialized():
        return run()
    with initialize_config_dir(config_dir=str(CONF), version_base=None):
        return run()


def _composed(name: str):
    return load_config(None, [f"+experiment={name}"])


# --- the tests -----------------------------------------------------------------


def test_every_experiment_config_is_documented_and_every_documented_one_exists():
    assert sorted(EXPERIMENT_ROWS) == _experiment_files()


def test_run_all_runs_the_experiments_the_readme_says_in_that_order():
    m = re.search(r"for name in ([^;]+);", RUN_ALL.read_text())
    assert m, "no `for name in ...;` loop in run_all.sh"
    in_script = m.group(1).split()
    documented = [n for n, r in EXPERIMENT_ROWS.items() if _strip(r["run_all.sh"]) == "yes"]
    assert in_script == documented
    assert all(_strip(r["run_all.sh"]) in ("yes", "no") for r in EXPERIMENT_ROWS.values())


@pytest.mark.parametrize("name", _experiment_files())
def test_documented_mode_case_and_budget_match_the_composed_config(name):
    row = EXPERIMENT_ROWS[name]
    cfg = _composed(name)
    assert cfg.mode == _strip(row["mode"])
    swept = _sweeper_params(name)
    case = _strip(row["case"])
    if case in CASES:
        assert cfg.case == case
        assert "+case" not in swept
    elif case == "swept":
        assert cfg.case is None and "+case" in swept
    else:
        assert case == "command line", f"case column of {name}: {case!r}"
        assert cfg.case is None and "+case" not in swept
    strategy, budget = _strip(row["strategy"]), _strip(row["budget"])
    if cfg.mode == "optimize":
        evo = cfg.evolution
        assert strategy == evo.strategy, f"{name}: README says {strategy}, config {evo.strategy}"
        if evo.strategy in ("cmaes", "portfolio"):
            composed = f"{evo.budget_evals} evaluations"
        else:
            composed = f"{evo.population_size} x {evo.generations}"
        assert budget == composed, (
            f"{name}: README says {budget!r}, the config composes {composed!r}"
        )
    else:
        assert (strategy, budget) == ("-", "-"), f"{name} does not optimise: its budget reads '-'"


@pytest.mark.parametrize("name", _experiment_files())
def test_documented_sweep_values_and_job_count_match_hydra_sweeper_params(name):
    row = EXPERIMENT_ROWS[name]
    documented = _assignments(row["swept"])
    swept = _sweeper_params(name)
    assert list(documented) == list(swept), f"{name}: swept parameters"
    for key, values in documented.items():
        assert len(values) == len(swept[key]) and all(
            _same(d, a) for d, a in zip(values, swept[key])
        ), f"{name}: {key} = {swept[key]}, README: {values}"
    assert int(_strip(row["jobs"])) == math.prod(len(v) for v in swept.values())


@pytest.mark.parametrize("name", _experiment_files())
def test_documented_fixed_values_are_what_the_config_sets(name):
    row = EXPERIMENT_ROWS[name]
    fixed = _assignments(row["fixed"])
    cfg = _composed(name)
    for key, (value, *more) in fixed.items():
        assert not more, f"{name}: fixed {key} has one value"
        assert _same(value, OmegaConf.select(cfg, key)), (
            f"{name}: {key} = {OmegaConf.select(cfg, key)}"
        )
    # nothing the file sets itself goes undocumented
    documented = set(fixed) | {"mode"}
    if _includes_shared(name):
        documented |= set(SHARED_ROWS)
    undocumented = set(_own_settings(name)) - documented
    assert not undocumented, f"{name} sets {sorted(undocumented)}, not in experiments/README.md"


def _group_overrides(name: str) -> dict:
    """``override /group: option`` entries of a config's defaults list, as {group: option}."""
    out = {}
    for entry in _yaml(name).get("defaults", []):
        if isinstance(entry, dict):
            for k, v in entry.items():
                if k.startswith("override /"):
                    out[k.removeprefix("override /")] = v
    return out


def test_shared_sweep_settings_table_matches_reoptimise_yaml():
    own = _own_settings(SHARED) | _group_overrides(SHARED)
    assert set(SHARED_ROWS) == set(own)
    for key, row in SHARED_ROWS.items():
        assert _same(_strip(row["value"]), own[key]), f"{SHARED}.yaml: {key} = {own[key]}"


@pytest.mark.parametrize("name", [n for n in _experiment_files() if _includes_shared(n)])
def test_shared_sweep_settings_reach_every_sweep(name):
    cfg = _composed(name)
    for key, row in SHARED_ROWS.items():
        # a group choice (`evolution/strategy`) shows in the composed config as the field it sets
        value = OmegaConf.select(cfg, key.replace("/", "."))
        assert _same(_strip(row["value"]), value), f"{name}: {key}"


def test_every_sweep_experiment_includes_the_shared_settings():
    assert all(_includes_shared(n) for n in _experiment_files() if n.startswith("sweep_"))
