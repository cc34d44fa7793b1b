"""Set a 3D window map beside its planar twin (two `mode=window` run directories of the same
settings but mission.dynamics): a table of the best date, payload, angle to the nose and exit
latitude of each, the per-date payload difference, and one figure (payload and angle to the nose
against the launch date, both maps).

Usage: python experiments/compare_windows.py PLANAR_RUN_DIR SPATIAL_RUN_DIR OUT.png [--label L]
"""

from __future__ import annotations

import argparse
import csv
import json
from datetime import datetime
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np


def read_map(run_dir: Path) -> dict[str, np.ndarray]:
    """window.csv as columns: dates (datetime), numbers (NaN where empty), feasible (bool)."""
    with open(run_dir / "window.csv", newline="") as fh:
        rows = list(csv.DictReader(fh))
    out: dict[str, np.ndarray] = {
        "date": np.asarray([datetime.fromisoformat(r["launch_date"]) for r in rows]),
        "feasible": np.asarray([r["feasible"] == "1" for r in rows]),
    }
    for key in rows[0]:
        if key in ("launch_date", "feasible", "flyby_date"):
            continue
        out[key] = np.asarray([float(r[key]) if r[key] else np.nan for r in rows])
    out["flyby_date"] = np.asarray([r["flyby_date"] for r in rows])
    return out


def best_row(m: dict[str, np.ndarray]) -> int:
    pay = np.where(m["feasible"], m["payload_kg"], -np.inf)
    return int(np.argmax(pay))


def describe(name: str, m: dict[str, np.ndarray]) -> dict:
    k = best_row(m)
    lat = m.get("exit_latitude_deg", np.zeros_like(m["payload_kg"]))
    return {
        "map": name,
        "feasible_dates": int(m["feasible"].sum()),
        "dates": int(m["feasible"].size),
        "best_date": m["date"][k].date().isoformat(),
        "payload_kg": round(float(m["payload_kg"][k]), 1),
        "angle_to_nose_deg": round(float(m["angle_to_nose_deg"][k]), 2),
        "exit_longitude_deg": round(float(m["exit_longitude_deg"][k]), 2),
        "exit_latitude_deg": round(float(lat[k]), 2),
        "flyby_date": m["flyby_date"][k][:10],
        "r_p_RJ": round(float(m["r_p_RJ"][k]), 3) if np.isfinite(m["r_p_RJ"][k]) else None,
        "median_feasible_angle_to_nose_deg": round(
            float(np.median(m["angle_to_nose_deg"][m["feasible"]])), 2
        ),
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("planar", type=Path)
    ap.add_argument("spatial", type=Path)
    ap.add_argument("out", type=Path)
    ap.add_argument("--label", default="")
    a = ap.parse_args()
    maps = {"planar": read_map(a.planar), "3d": read_map(a.spatial)}
    if not np.array_equal(maps["planar"]["date"], maps["3d"]["date"]):
        raise SystemExit("the two maps have different dates")
    rows = [describe(k, m) for k, m in maps.items()]
    both = maps["planar"]["feasible"] & maps["3d"]["feasible"]
    diff = maps["3d"]["payload_kg"][both] - maps["planar"]["payload_kg"][both]
    summary = {
        "maps": rows,
        "both_feasible_dates": int(both.sum()),
        "payload_3d_minus_planar_kg": {
            "median": round(float(np.median(diff)), 1) if diff.size else None,
            "min": round(float(diff.min()), 1) if diff.size else None,
            "max": round(float(diff.max()), 1) if diff.size else None,
        },
    }
    print(json.dumps(summary, indent=2))
    fig, (ax, bx) = plt.subplots(2, 1, figsize=(12, 7), sharex=True)
    for name, m, mark in (("planar", maps["planar"], "o"), ("3D", maps["3d"], "^")):
        f = m["feasible"]
        ax.plot(m["date"][f], m["payload_kg"][f], mark, ms=4, label=f"{name} ({f.sum()} dates)")
        bx.plot(m["date"][f], m["angle_to_nose_deg"][f], mark, ms=4, label=name)
    bx.axhline(5.2, color="grey", ls="--", lw=0.8, label="the nose's latitude (planar floor)")
    ax.set_ylabel("payload to 200 AU [kg] (feasible dates)")
    bx.set_ylabel("exit angle to the nose [deg]")
    bx.set_xlabel("launch date (TDB)")
    ax.set_title(f"planar vs 3D window map {a.label}".strip())
    for x in (ax, bx):
        x.grid(alpha=0.3)
        x.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(a.out, dpi=110)
    (a.out.with_suffix(".json")).write_text(json.dumps(summary, indent=2) + "\n")


if __name__ == "__main__":
    main()
