"""Files: genome files (and a Pareto front's genomes), and what run directories hold: JSON
(non-finite -> null), CSV; all written atomically (temporary file, fsync, rename)."""

from __future__ import annotations

import csv
import io
import json
import math
import os
import zipfile
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from ..model.genome import INPUT_SETS, N_INPUTS, GenomeError, Layout

if TYPE_CHECKING:
    import jax


def jsonable(x: Any) -> Any:
    """Python scalars / lists for JSON; NaN and inf become None (null): they do not exist."""
    if isinstance(x, dict):
        return {k: jsonable(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [jsonable(v) for v in x]
    if isinstance(x, np.ndarray):
        return jsonable(x.tolist())
    if isinstance(x, (np.bool_, bool)):
        return bool(x)
    if isinstance(x, (np.integer,)):
        return int(x)
    if isinstance(x, (np.floating, float)):
        v = float(x)
        return v if math.isfinite(v) else None
    return x


def atomic_write(path: str | Path, data: bytes | str) -> None:
    """Replace ``path`` by ``data`` (str: UTF-8) atomically and durably: the bytes go to
    ``<name>.tmp`` in the same directory, are flushed and fsynced, then renamed over ``path`` (a
    reader, or a run killed at any moment, sees the old file or the new one, never a partial
    one)."""
    p = Path(path)
    payload = data.encode("utf-8") if isinstance(data, str) else bytes(data)
    tmp = p.with_name(p.name + ".tmp")
    with open(tmp, "wb") as fh:
        fh.write(payload)
        fh.flush()
        os.fsync(fh.fileno())
    os.replace(tmp, p)


def atomic_write_text(path: str | Path, text: str) -> None:
    """Text file replaced atomically (see atomic_write)."""
    atomic_write(path, text)


def write_json(path: str | Path, data: Any) -> None:
    """``data`` as indented JSON (non-finite numbers -> null), replaced atomically."""
    atomic_write(path, json.dumps(jsonable(data), indent=1))


def write_csv(path: str | Path, columns: dict[str, np.ndarray], *, fmt: str = "%.10g") -> None:
    """Columns of equal length -> CSV with a header row, replaced atomically."""
    names = list(columns)
    rows = np.column_stack([np.asarray(columns[n], dtype=np.float64) for n in names])
    buf = io.StringIO(newline="")
    w = csv.writer(buf)
    w.writerow(names)
    for row in rows:
        w.writerow([fmt % v for v in row])
    atomic_write(path, buf.getvalue())


def write_table(
    path: str | Path, header: tuple[str, ...], rows: list[tuple], *, fmt: str = "%.10g"
) -> None:
    """Rows of mixed values -> CSV with a header row, replaced atomically: numbers as ``fmt``,
    strings as they are, None / NaN / inf as an empty cell (the value does not exist)."""

    def cell(v) -> str:
        if v is None:
            return ""
        if isinstance(v, str):
            return v
        if isinstance(v, (bool, np.bool_)):
            return "1" if v else "0"
        x = float(v)
        return fmt % x if math.isfinite(x) else ""

    buf = io.StringIO(newline="")
    w = csv.writer(buf)
    w.writerow(header)
    for row in rows:
        w.writerow([cell(v) for v in row])
    atomic_write(path, buf.getvalue())


def read_csv(path: str | Path) -> dict[str, np.ndarray]:
    """The columns of a CSV written by write_csv (all values as float64)."""
    with open(path, newline="") as fh:
        r = csv.reader(fh)
        names = next(r)
        data = np.asarray([[float(v) for v in row] for row in r], dtype=np.float64)
    data = data.reshape(-1, len(names))
    return {n: data[:, i] for i, n in enumerate(names)}


def genome_sky(layout: Layout) -> str:
    """The sky a layout's genomes belong to: "real" with mission genes, else "ideal"."""
    return "real" if layout.n_mission else "ideal"


def pad_mission_genes(genome: np.ndarray, layout: Layout, values: tuple[float, ...]) -> np.ndarray:
    """A sky=ideal genome (its network) with mission genes ``values`` appended for ``layout``
    (sky=real): the explicit way to run a published genome under the real sky."""
    g = np.asarray(genome, dtype=np.float64)
    if g.size != layout.network_end or len(values) != layout.n_mission:
        raise GenomeError(
            f"padding a genome of {g.size} genes with {len(values)} mission genes: the layout "
            f"needs {layout.network_end} + {layout.n_mission}"
        )
    return np.concatenate([g, np.asarray(values, dtype=np.float64)])


# a Pareto front's genomes (mode=pareto's pareto_genomes.npz): the format tag and the layout
# fields stored with them
FRONT_FORMAT = "sombrero_jax pareto front 1"
_LAYOUT_FIELDS = ("n_inputs", "hidden_width", "n_hidden_layers", "n_outputs", "n_mission")


def save_front(
    path: str | Path,
    genomes: np.ndarray,
    layout: Layout,
    *,
    case: str | None,
    note: str,
    columns: dict[str, np.ndarray],
    text: dict[str, str] | None = None,
) -> None:
    """Write the genomes of a front (K, L), one row per front point, as an .npz (atomically):
    with the layout and sky that reload them (load_genome's ``index``), and per point the
    ``columns`` (name -> (K,) numbers); ``text``: further strings (e.g. the launch date)."""
    g = np.asarray(genomes, dtype=np.float64).reshape(-1, layout.length)
    names = list(columns)
    arrays = {
        "format": np.str_(FRONT_FORMAT),
        "genomes": g,
        "layout": np.asarray([getattr(layout, f) for f in _LAYOUT_FIELDS], dtype=np.int64),
        "sky": np.str_(genome_sky(layout)),
        "case": np.str_(case or ""),
        "note": np.str_(note),
        "columns": np.asarray(names, dtype=np.str_),
        "values": np.stack([np.asarray(columns[n], dtype=np.float64) for n in names], axis=1)
        if names
        else np.zeros((len(g), 0)),
    }
    for k, v in (text or {}).items():
        arrays[f"text_{k}"] = np.str_(v)
    buf = io.BytesIO()
    np.savez(buf, **arrays)
    atomic_write(path, buf.getvalue())


def _front_genome(p: Path, path: str | Path, index: int | None) -> tuple[np.ndarray, dict]:
    """(genome, metadata in the JSON files' keys) of front point ``index`` of a save_front
    file."""
    where = f"genome={str(path)!r}"
    try:
        with np.load(p, allow_pickle=False) as z:
            a = {k: z[k] for k in z.files}
        if str(a["format"]) != FRONT_FORMAT:
            raise ValueError(f"format {str(a['format'])!r}, not {FRONT_FORMAT!r}")
        genomes = np.asarray(a["genomes"], dtype=np.float64)
        lay = dict(zip(_LAYOUT_FIELDS, (int(v) for v in a["layout"])))
    except (OSError, ValueError, KeyError, EOFError, zipfile.BadZipFile) as exc:
        raise GenomeError(f"{where}: not a Pareto front file ({exc})") from None
    k = len(genomes)
    if index is None or not 0 <= int(index) < k:
        allowed = f"pareto.index=0..{k - 1}" if k else "none: the front is empty"
        raise GenomeError(
            f"{where} is a Pareto front of {k} genomes: choose one with pareto.index "
            f"(pareto.index={index!r}; allowed {allowed}, the rows of pareto.csv)"
        )
    i = int(index)
    data = {
        "case": str(a["case"]) or None,
        "genome": genomes[i].tolist(),
        "layout": lay,
        "sky": str(a["sky"]),
        "note": f"{a['note']} (front point {i} of {k})",
        "pareto_index": i,
        **{str(c): float(v) for c, v in zip(a["columns"], a["values"][i])},
        **{key[5:]: str(v) for key, v in a.items() if key.startswith("text_")},
    }
    return genomes[i], data


def load_genome(
    path: str | Path,
    layout: Layout | None = None,
    *,
    pad_mission: tuple[float, ...] | None = None,
    index: int | None = None,
) -> tuple[np.ndarray, dict]:
    """Read a genome JSON file, or front point ``index`` of a Pareto front's .npz (save_front,
    mode=pareto's pareto_genomes.npz; ``index`` is its row in pareto.csv); return (genome (L,),
    metadata). Checks its length and its sky (the file's "sky", "ideal" where absent) against
    `layout`.

    A sky=ideal file under a sky=real layout is refused, unless ``pad_mission`` gives the mission
    genes to append (pad_mission_genes); a sky=real file under a sky=ideal layout is refused.
    """
    p = Path(path)
    if not p.is_file():
        raise GenomeError(f"genome={str(path)!r}: no such file")
    if p.suffix == ".npz":
        genome, data = _front_genome(p, path, index)
    elif index is not None:
        raise GenomeError(
            f"pareto.index={index!r} chooses a point of a Pareto front (pareto_genomes.npz), "
            f"but genome={str(path)!r} is a single genome: drop pareto.index"
        )
    else:
        try:
            data = json.loads(p.read_text())
            genome = np.asarray(data["genome"], dtype=np.float64)
        except (json.JSONDecodeError, KeyError, TypeError, ValueError) as exc:
            raise GenomeError(f"genome={str(path)!r}: not a genome file ({exc})") from None
    if genome.ndim != 1 or not np.all(np.isfinite(genome)):
        raise GenomeError(f"genome={str(path)!r}: 'genome' must be a flat list of finite numbers")
    file_inputs = (data.get("layout") or {}).get("n_inputs", N_INPUTS)
    if layout is not None and file_inputs != layout.n_inputs:
        names = {v: k for k, v in INPUT_SETS.items()}
        raise GenomeError(
            f"genome={str(path)!r} is a network of {file_inputs} inputs "
            f"(controller.inputs={names.get(file_inputs, '?')}) but the config has "
            f"controller.inputs={layout.inputs} ({layout.n_inputs} inputs): use a genome of that "
            "input set (a cold start: init.genome=null / window.start_genome=null)"
        )
    file_sky = str(data.get("sky", "ideal"))
    if layout is not None and file_sky != genome_sky(layout):
        if file_sky == "ideal" and pad_mission is not None:
            genome = pad_mission_genes(genome, layout, pad_mission)
        else:
            raise GenomeError(
                f"genome={str(path)!r} is a sky={file_sky} genome ({genome.size} genes) but the "
                f"config has mission.sky={genome_sky(layout)} ({layout.length} genes; sky=real "
                "appends the mission genes launch day, flyby r_p, flyby side): use a genome of "
                "that sky"
            )
    if layout is not None and genome.size != layout.length:
        raise GenomeError(
            f"genome={str(path)!r} has {genome.size} genes but the controller "
            f"(controller.hidden_width={layout.hidden_width}, "
            f"controller.n_hidden_layers={layout.n_hidden_layers}) needs {layout.length}"
        )
    return genome, data


def save_genome(
    path: str | Path,
    genome: np.ndarray | jax.Array,
    layout: Layout,
    *,
    case: str | None,
    note: str,
    fixed_initial_conditions: dict | None = None,
    extra: dict | None = None,
) -> None:
    """Write a genome file in the format of conf/genomes/*.json (atomically)."""
    g = np.asarray(genome, dtype=np.float64)
    ic = fixed_initial_conditions or {
        "C3_km2_s2": float(g[0]),
        "launch_angle_rad": float(g[1]),
        "mu_pp": float(g[2]),
    }
    data = {
        "case": case,
        "genome": [float(x) for x in g],
        "layout": {
            "n_inputs": layout.n_inputs,
            "hidden_width": layout.hidden_width,
            "n_hidden_layers": layout.n_hidden_layers,
            "n_outputs": layout.n_outputs,
            "n_mission": layout.n_mission,
        },
        "sky": genome_sky(layout),
        "fixed_initial_conditions": ic,
        "note": note,
    }
    if extra:
        data.update(extra)
    atomic_write(path, json.dumps(data, indent=1))
