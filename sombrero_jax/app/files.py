"""Files: genome files (and a Pareto front's genomes), and what run directories hold: JSON
(non-finite -> null), CSV; all written atomically (temporary file, fsync, rename).

A genome file records its layout, its sky and its dynamics ("planar" where absent: every file
written before mission.dynamics=3d). A planar genome loads into a 3D layout as the 3D genome that
flies it (model/genome.py embed_planar_genome); a 3D genome never loads into a planar layout.
"""

from __future__ import annotations

import csv
import dataclasses
import io
import json
import math
import os
import zipfile
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from ..model.genome import (
    DYNAMICS,
    INPUT_SETS,
    INPUT_SETS_3D,
    MISSION_GENES,
    MISSION_GENES_3D,
    N_INPUTS,
    N_OUTPUTS_3D,
    GenomeError,
    Layout,
    embed_planar_genome,
)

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
    """A sky=ideal genome (its network, and under 3d its launch declination) with mission genes
    ``values`` appended for ``layout`` (sky=real): the explicit way to run a published genome
    under the real sky. Under 3d the third value is the B-plane angle (rad), not the side."""
    g = np.asarray(genome, dtype=np.float64)
    if g.size != layout.mission_start or len(values) != layout.n_mission:
        raise GenomeError(
            f"padding a genome of {g.size} genes with {len(values)} mission genes: the layout "
            f"needs {layout.mission_start} + {layout.n_mission}"
        )
    return np.concatenate([g, np.asarray(values, dtype=np.float64)])


def describe_pad(layout: Layout, values: tuple[float, ...]) -> str:
    """The flyby genes of a pad_mission_genes pad, for a log line."""
    if layout.dynamics == "3d":
        return f"r_p = {values[1]:g} R_J, B-plane angle {math.degrees(values[2]):g} deg"
    return f"r_p = {values[1]:g} R_J, side {values[2]:+g}"


def planar_layout(layout: Layout) -> Layout:
    """The planar layout that a 3D layout extends (its width, depth, input set and mission
    genes: model/genome.py layout_3d_of's inverse); a planar layout itself."""
    if layout.dynamics == "planar":
        return layout
    return Layout(
        hidden_width=layout.hidden_width,
        n_hidden_layers=layout.n_hidden_layers,
        n_inputs=layout.n_planar_inputs,
        n_mission=layout.n_mission,
    )


def file_dynamics(data: dict) -> str:
    """The dynamics of a genome file's contents: its "dynamics", else "3d" for a network of the
    3D outputs and "planar" otherwise (the files written before mission.dynamics=3d)."""
    if data.get("dynamics") is not None:
        return str(data["dynamics"])
    n_out = (data.get("layout") or {}).get("n_outputs")
    return "3d" if n_out == N_OUTPUTS_3D else "planar"


# the metadata key load_genome sets on a planar genome it embedded into a 3D layout
EMBEDDED = "embedded_planar"


def embedding_note(path: str | Path, meta: dict) -> str | None:
    """The line a caller prints when load_genome flew a planar genome in 3D (None otherwise)."""
    if not meta.get(EMBEDDED):
        return None
    flyby = ", B-plane angle 0/180 deg (its flyby side +1/-1)" if meta.get("sky") == "real" else ""
    return (
        f"{Path(path).name} is a planar genome: flown in 3D with zero out-of-plane steering, "
        f"launch declination 0{flyby}"
    )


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
        "dynamics": np.str_(layout.dynamics),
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
        "dynamics": str(a["dynamics"]) if "dynamics" in a else "planar",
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
    metadata). Checks its length, its sky (the file's "sky", "ideal" where absent) and its
    dynamics (file_dynamics) against `layout`.

    A sky=ideal file under a sky=real layout is refused, unless ``pad_mission`` gives the mission
    genes to append (pad_mission_genes, in ``layout``'s convention: under 3d the third is the
    B-plane angle, rad); a sky=real file under a sky=ideal layout is refused. A planar file under
    a 3D layout becomes the 3D genome that flies it (model/genome.py embed_planar_genome: zero
    out-of-plane steering, launch declination 0, its side gene as the B-plane angle 0 / pi), and
    the metadata's EMBEDDED is set (embedding_note); a 3D file under a planar layout is refused.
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
    if layout is None:
        return genome, data
    dyn = file_dynamics(data)
    if dyn not in DYNAMICS or (dyn == "3d" and layout.dynamics == "planar"):
        raise GenomeError(
            f"genome={str(path)!r} is a mission.dynamics={dyn} genome ({genome.size} genes) but "
            f"the config has mission.dynamics={layout.dynamics} ({layout.length} genes): set "
            "mission.dynamics=3d, or use a planar genome (a 3D genome cannot fly in the plane)"
        )
    embed = dyn == "planar" and layout.dynamics == "3d"
    target = planar_layout(layout) if embed else layout  # the layout the file's genes are of
    file_inputs = (data.get("layout") or {}).get("n_inputs", N_INPUTS)
    if file_inputs != target.n_inputs:
        names = {v: k for k, v in (INPUT_SETS if dyn == "planar" else INPUT_SETS_3D).items()}
        raise GenomeError(
            f"genome={str(path)!r} is a network of {file_inputs} inputs "
            f"(controller.inputs={names.get(file_inputs, '?')}) but the config has "
            f"controller.inputs={layout.inputs} ({target.n_inputs} inputs): use a genome of that "
            "input set (a cold start: init.genome=null / window.start_genome=null)"
        )
    file_sky = str(data.get("sky", "ideal"))
    padded = file_sky != genome_sky(target)
    if padded and (file_sky != "ideal" or pad_mission is None):
        genes = ", ".join(MISSION_GENES_3D if layout.dynamics == "3d" else MISSION_GENES)
        raise GenomeError(
            f"genome={str(path)!r} is a sky={file_sky} genome ({genome.size} genes) but the "
            f"config has mission.sky={genome_sky(layout)} ({layout.length} genes; sky=real "
            f"appends the mission genes {genes}): use a genome of that sky"
        )
    need = target.mission_start if padded else target.length
    if padded and genome.size != need:
        raise GenomeError(
            f"padding a genome of {genome.size} genes with {len(pad_mission)} mission genes: "
            f"the layout needs {need} + {target.n_mission}"
        )
    if genome.size != need:
        raise GenomeError(
            f"genome={str(path)!r} has {genome.size} genes but the controller "
            f"(controller.hidden_width={layout.hidden_width}, "
            f"controller.n_hidden_layers={layout.n_hidden_layers}, "
            f"mission.dynamics={dyn}) needs {target.length}"
        )
    if embed:
        network = dataclasses.replace(target, n_mission=0) if padded else target
        genome = embed_planar_genome(network, genome)
        data = {**data, EMBEDDED: True}
    if padded:
        genome = pad_mission_genes(genome, layout, pad_mission)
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
    ic = dict(
        fixed_initial_conditions
        or {"C3_km2_s2": float(g[0]), "launch_angle_rad": float(g[1]), "mu_pp": float(g[2])}
    )
    if layout.dynamics == "3d":  # the launch declination gene (rad), where not given
        ic.setdefault("launch_dec_rad", float(g[layout.dec_gene]))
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
        "dynamics": layout.dynamics,
        "fixed_initial_conditions": ic,
        "note": note,
    }
    if extra:
        data.update(extra)
    atomic_write(path, json.dumps(data, indent=1))
