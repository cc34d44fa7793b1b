"""The device-aware evaluator settings and the device check (solve/devices.py,
benchmarks/device_check.sh).

- ``solver.lanes=auto`` / ``solver.bucket=auto`` (the defaults) resolve on a CPU to the integers
  they replaced (128, 1024): the same Static, the same compiled program, bitwise the same metrics;
  on a GPU (a faked backend: the resolver is a pure function of the platform and the device
  count) to 16384 lanes per device and a bucket of lanes x devices.
- A population split over devices runs one lane pool per device whose while loops stop on their
  own: the compiled program has no collective inside any loop.
- The device check runs on this CPU at small sizes and writes every field.
"""

from __future__ import annotations

import json
import math
import os
import re
import subprocess
import sys
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from jax.sharding import Mesh
from jax.sharding import PartitionSpec as P

from sombrero_jax import load_config
from sombrero_jax.app.adapters import make_params, spec_of, static_of
from sombrero_jax.app.schema import ConfigError, SolverConfig
from sombrero_jax.search import ga as ev
from sombrero_jax.solve import static as static_mod
from sombrero_jax.solve.batch import (
    evaluate_batch,
    evaluate_batch_stats,
    evaluate_core,
    host_devices,
    pool_width,
)
from sombrero_jax.solve.devices import AUTO, resolve, tuning
from sombrero_jax.solve.static import Static

ROOT = Path(__file__).resolve().parents[1]
SCREEN = 1e-7  # evolution.screen_rtol default
CPU_LANES, CPU_BUCKET = 128, 1024  # the defaults before auto (docs/performance.md)


# --- auto: a pure function of (platform, device count) ---------------------------------------


@pytest.mark.parametrize("n_devices", [1, 2, 16])
def test_auto_on_a_cpu_is_the_measured_integers_for_any_device_count(n_devices):
    assert resolve(AUTO, AUTO, "cpu", n_devices) == (CPU_LANES, CPU_BUCKET)
    assert resolve(8, AUTO, "cpu", n_devices) == (8, CPU_BUCKET)  # explicit lanes are kept
    assert resolve(AUTO, 333, "cpu", n_devices) == (CPU_LANES, 333)


@pytest.mark.parametrize("platform", ["gpu", "cuda", "rocm", "tpu"])
@pytest.mark.parametrize("n_devices", [1, 4])
def test_auto_on_a_gpu_fills_every_device_with_a_wide_pool(platform, n_devices):
    lanes, bucket = resolve(AUTO, AUTO, platform, n_devices)
    assert lanes == 16384 and bucket == lanes * n_devices
    assert lanes >= 10_000  # launch-bound: 1e4-1e5 lanes in flight per call
    assert resolve(4096, AUTO, platform, n_devices) == (4096, 4096 * n_devices)
    assert resolve(AUTO, 1000, platform, n_devices) == (16384, 1000)
    # the pool is as wide as a device's share (no CPU-style narrowing), metrics in big blocks
    share = bucket // n_devices
    s = Static(lanes=lanes, bucket=bucket)
    assert pool_width(s, share, platform) == lanes
    assert pool_width(s, 100, platform) == 100
    assert pool_width(s, share, "cpu") == share // 32  # the CPU rule narrows the same Static
    assert tuning(platform).metrics_batch >= 1024 > tuning("cpu").metrics_batch


def test_a_static_resolves_auto_for_the_backend_it_finds(monkeypatch):
    """Static is where auto is resolved: on a faked 2-GPU backend it holds the GPU numbers."""
    monkeypatch.setattr(static_mod, "backend", lambda d=0: ("gpu", 2))
    s = Static(lanes=AUTO, bucket=AUTO)
    assert (s.lanes, s.bucket) == (16384, 32768)
    assert type(s.lanes) is int and type(s.bucket) is int
    assert Static(lanes=512, bucket=AUTO).bucket == 1024
    monkeypatch.setattr(static_mod, "backend", lambda d=0: ("cpu", 2))
    assert Static(lanes=AUTO, bucket=AUTO) == Static(lanes=CPU_LANES, bucket=CPU_BUCKET)


@pytest.mark.parametrize("bad", [0, -1, "fast", "Auto", 2.5, True, None])
def test_a_static_refuses_a_bad_setting(bad):
    with pytest.raises(ValueError, match="lanes"):
        Static(lanes=bad)
    with pytest.raises(ValueError, match="bucket"):
        Static(bucket=bad)


# --- the config ----------------------------------------------------------------------------


def test_auto_is_the_default_and_integers_still_work():
    assert SolverConfig.lanes == AUTO and SolverConfig.bucket == AUTO
    cfg = load_config("direct", ["solver.lanes=256", "solver.bucket=2048"])
    assert (cfg.solver.lanes, cfg.solver.bucket) == (256, 2048)
    s = static_of(cfg)
    assert (s.lanes, s.bucket) == (256, 2048)


@pytest.mark.parametrize(
    "override, field",
    [
        ("solver.lanes=fast", "solver.lanes"),
        ("solver.lanes=0", "solver.lanes"),
        ("solver.bucket=-4", "solver.bucket"),
        ("solver.bucket=AUTO", "solver.bucket"),
    ],
)
def test_a_bad_setting_is_named_with_its_allowed_values_before_any_compile(override, field):
    before = evaluate_core._cache_size()
    with pytest.raises(ConfigError) as exc:
        load_config("direct", [override])
    msg = str(exc.value)
    assert msg.startswith(f"{field}=") and "an integer >= 1 or 'auto'" in msg
    assert evaluate_core._cache_size() == before


def test_auto_static_is_the_integer_static_on_this_cpu():
    """The same jit key: auto compiles nothing the integers had not."""
    assert jax.devices()[0].platform == "cpu"
    auto = static_of(load_config("direct", ["solver.lanes=auto", "solver.bucket=auto"]))
    ints = static_of(load_config("direct", [f"solver.lanes={CPU_LANES}", "solver.bucket=1024"]))
    assert auto == ints and hash(auto) == hash(ints)
    assert (auto.lanes, auto.bucket) == (CPU_LANES, CPU_BUCKET)
    assert static_of(load_config("direct")) == ints  # the default


def test_auto_metrics_are_bitwise_those_of_the_integers(cfg_direct, published_genomes):
    spec = spec_of(cfg_direct)
    base = np.stack([published_genomes["direct"], published_genomes["jga"]] * 3)
    mutants = np.asarray(ev.mutate(jax.random.PRNGKey(3), spec, jnp.asarray(base), 0.1, 0.1))
    g = jnp.asarray(np.concatenate([base[:2], mutants]))
    params = make_params(cfg_direct, rtol=SCREEN, atol=SCREEN)
    ints = Static(static_of(cfg_direct).layout, lanes=CPU_LANES, bucket=CPU_BUCKET)
    auto = Static(static_of(cfg_direct).layout, lanes=AUTO, bucket=AUTO)
    a = evaluate_batch(ints, params, g)
    compiled = evaluate_core._cache_size()
    b = evaluate_batch(auto, params, g)
    assert evaluate_core._cache_size() == compiled  # no new program
    for k, v in a._asdict().items():
        np.testing.assert_array_equal(np.asarray(v), np.asarray(getattr(b, k)), err_msg=k)
    assert np.all(np.asarray(a.n_steps) > 0) and np.asarray(a.fitness)[0] >= 4.0


# --- the split over devices: no global predicate --------------------------------------------

_COLLECTIVE = re.compile(
    r"\b(all-reduce|all-gather|all-to-all|collective-permute|reduce-scatter|"
    r"collective-broadcast)(-start)?\("
)
_CALLS = re.compile(
    r"\b(?:condition|body|calls|to_apply|true_computation|false_computation)=%?([\w.\-]+)"
)
_BRANCHES = re.compile(r"branch_computations=\{([^}]*)\}")
_WHILE = re.compile(r"\bwhile\(.*?condition=%?([\w.\-]+), body=%?([\w.\-]+)")


def _computations(hlo: str) -> dict[str, str]:
    """{computation name: its text} of an HLO module's text."""
    out, name, lines = {}, None, []
    for line in hlo.splitlines():
        m = re.match(r"^(?:ENTRY )?%?([\w.\-]+) (?:\(.*\) -> .*)?\{\s*$", line)
        if m and name is None:
            name, lines = m[1], []
        elif line.startswith("}") and name is not None:
            out[name], name = "\n".join(lines), None
        elif name is not None:
            lines.append(line)
    return out


def _collectives_in_loops(hlo: str) -> tuple[int, list[str]]:
    """(number of while loops, collectives in any computation a loop runs)."""
    comps = _computations(hlo)
    loops = [m.groups() for text in comps.values() for m in _WHILE.finditer(text)]
    todo, seen = [c for pair in loops for c in pair], set()
    while todo:
        c = todo.pop()
        if c in seen or c not in comps:
            continue
        seen.add(c)
        todo += _CALLS.findall(comps[c])
        for group in _BRANCHES.findall(comps[c]):
            todo += [b.strip().lstrip("%") for b in group.split(",")]
    found = [f"{c}: {m[0]}" for c in sorted(seen) for m in _COLLECTIVE.finditer(comps[c])]
    return len(loops), found


def _two_devices() -> list:
    if len(jax.devices()) < 2:
        pytest.skip("one device (the test run configures one CPU device per core)")
    return jax.devices()[:2]


def test_the_hlo_check_sees_a_global_loop_predicate():
    """A shard_map loop that stops on a psum of both devices' counters is caught."""
    mesh = Mesh(np.asarray(_two_devices()), ("pop",))

    def local(x):
        def cond(c):
            return jax.lax.psum(c[0], "pop") < 10

        return jax.lax.while_loop(cond, lambda c: (c[0] + 1, c[1] * 2), (x[0], x))[1]

    f = jax.jit(jax.shard_map(local, mesh=mesh, in_specs=P("pop"), out_specs=P("pop")))
    hlo = f.lower(jnp.arange(2, dtype=jnp.int32)).compile().as_text()
    n_loops, found = _collectives_in_loops(hlo)
    assert n_loops >= 1 and found


def test_each_devices_lane_pool_stops_on_its_own(cfg_direct, published_genomes):
    """The evaluator's program split over two devices: while loops, none with a collective; and
    a bucket whose only genome is on device 0 leaves device 1's loops at zero iterations."""
    _two_devices()
    s = Static(static_of(cfg_direct).layout, n_save=64, lanes=AUTO, bucket=128, devices=2)
    assert len(host_devices(s, s.bucket)) == 2
    params = make_params(cfg_direct, rtol=SCREEN, atol=SCREEN)
    genome = published_genomes["direct"]
    g = jnp.asarray(np.broadcast_to(genome, (s.bucket, genome.size)))
    compiled = evaluate_core.lower(s, params, g, np.int32(0)).compile()
    n_loops, found = _collectives_in_loops(compiled.as_text())
    assert n_loops >= 3  # the pool's phases, its save loop, the metric blocks
    assert not found, found
    _, lane_steps = evaluate_batch_stats(
        s, params, g[:1], core=lambda _s, p, c, v: compiled(p, c, v)
    )
    ls = np.asarray(lane_steps)
    assert ls.shape == (2,) and ls[0] > 0 and ls[1] == 0


# --- the device check ----------------------------------------------------------------------


def test_device_check_writes_every_field_on_this_cpu(tmp_path):
    out = tmp_path / "check.json"
    budget, sizes = 1280, (32, 64)
    env = dict(os.environ, PYTHON=sys.executable)
    env.pop("OUT", None)
    res = subprocess.run(
        ["bash", str(ROOT / "benchmarks" / "device_check.sh"), str(out)]
        + ["--sizes", ",".join(map(str, sizes)), "--budget", str(budget), "--repeats", "1"],
        capture_output=True,
        text=True,
        env=env,
        cwd=tmp_path,
        timeout=600,
    )
    assert res.returncode == 0, res.stdout[-3000:] + res.stderr[-3000:]
    r = json.loads(out.read_text())
    for key in ("format", "date_utc", "jax_version", "jaxlib_version", "devices", "solver"):
        assert key in r, key
    assert r["platform"] == r["device_kind"] == "cpu"
    assert r["devices"] and all(d["platform"] == "cpu" for d in r["devices"])
    assert r["jax_version"] == jax.__version__
    assert (r["solver"]["lanes"], r["solver"]["bucket"]) == (CPU_LANES, CPU_BUCKET)
    tp = r["throughput"]
    assert [row["population_size"] for row in tp["rows"]] == list(sizes)
    for row in tp["rows"]:
        assert "error" not in row and "skipped" not in row, row
        for key in ("trajectories_per_s", "trajectories_per_s_min", "compile_s", "wall_s"):
            assert math.isfinite(row[key]) and row[key] > 0, (key, row)
    assert tp["rtol"] == SCREEN and set(tp["trajectories_per_s"]) == {str(n) for n in sizes}
    mc = r["main_command"]
    assert mc["returncode"] == 0 and not mc["interrupted_at_deadline"], mc["output_tail"]
    assert mc["evaluations"] == budget and mc["wall_s"] > 0
    assert isinstance(mc["payload_kg"], float) and math.isfinite(mc["payload_kg"])
    assert isinstance(mc["fitness"], float) and mc["fitness"] > 0
    assert (tmp_path / "device_check_main_run" / "summary.json").is_file()
    assert not Path(r["compile_cache"]["dir"]).exists()  # the driver's own cache is removed
