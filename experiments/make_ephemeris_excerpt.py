"""Excerpt the DE421 Chebyshev coefficients the package needs into a small npz.

Reads ``de421.bsp`` (by default the copy shipped by the ``skyfield-data`` package) with
``jplephem`` and writes ``sombrero_jax/conf/ephemeris/de421_excerpt.npz`` holding, for each of
the three SPK type-2 segments

    sun      SSB (0) -> Sun (10)
    emb      SSB (0) -> Earth-Moon barycentre (3)
    jupiter  SSB (0) -> Jupiter barycentre (5)

the initial epoch of the first kept interval (``<name>_init_jd``, JD TDB), the interval length
(``<name>_interval_days``) and the coefficients (``<name>_coef``, shape (n_intervals, 3, n_coef),
km; components x, y, z of ICRF/J2000 equatorial), restricted to the whole intervals that cover
2020-01-01 .. 2053-01-01 TDB (the interval holding the end date is kept whole). The coefficients
are copied bit for bit, so the excerpt evaluates to exactly what DE421 gives. Metadata (source
file, segment ids, date range, frame and units) is stored as string entries.

Usage:  python experiments/make_ephemeris_excerpt.py [--bsp PATH] [--out PATH]
"""

from __future__ import annotations

import argparse
import os
from datetime import date
from pathlib import Path

import numpy as np
import skyfield_data
from jplephem.spk import SPK

ROOT = Path(__file__).resolve().parent.parent
DEFAULT_OUT = ROOT / "sombrero_jax" / "conf" / "ephemeris" / "de421_excerpt.npz"
DEFAULT_BSP = Path(os.path.dirname(skyfield_data.__file__)) / "data" / "de421.bsp"

START_ISO, END_ISO = "2020-01-01", "2053-01-01"
JD_START = 2458849.5  # 2020-01-01T00:00 TDB
JD_END = JD_START + (date(2053, 1, 1) - date(2020, 1, 1)).days  # 2053-01-01T00:00 TDB
SEGMENTS = {"sun": (0, 10), "emb": (0, 3), "jupiter": (0, 5)}  # name -> (center, target)


def excerpt(kernel: SPK, center: int, target: int) -> tuple[float, float, np.ndarray]:
    """(init_jd, interval_days, coef (n, 3, k)) of the whole intervals over [JD_START, JD_END]."""
    segment = kernel[center, target]
    if segment.data_type != 2:
        raise ValueError(f"segment {center}->{target} is SPK type {segment.data_type}, expected 2")
    init_jd, interval_days, coef = segment.load_array()  # coef: (3, n, k)
    coef = np.ascontiguousarray(np.transpose(coef, (1, 0, 2)))  # (n, 3, k)
    n = coef.shape[0]
    first = int(np.floor((JD_START - init_jd) / interval_days))
    last = int(np.floor((JD_END - init_jd) / interval_days))  # the one holding JD_END, kept whole
    if first < 0 or last >= n:
        raise ValueError(f"segment {center}->{target} does not cover {START_ISO} .. {END_ISO}")
    kept = coef[first : last + 1].copy()
    return float(init_jd + first * interval_days), float(interval_days), kept


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument(
        "--bsp", type=Path, default=DEFAULT_BSP, help="DE421 SPK file (default: skyfield-data's)"
    )
    ap.add_argument("--out", type=Path, default=DEFAULT_OUT)
    args = ap.parse_args()

    arrays: dict[str, np.ndarray] = {}
    spans = []
    kernel = SPK.open(str(args.bsp))
    try:
        for name, (center, target) in SEGMENTS.items():
            init_jd, interval_days, coef = excerpt(kernel, center, target)
            arrays[f"{name}_init_jd"] = np.float64(init_jd)
            arrays[f"{name}_interval_days"] = np.float64(interval_days)
            arrays[f"{name}_coef"] = coef
            end_jd = init_jd + interval_days * coef.shape[0]
            spans.append((init_jd, end_jd))
            print(
                f"{name:8s} {center}->{target}: JD {init_jd:.1f} .. {end_jd:.1f}, "
                f"{interval_days:g} d x {coef.shape[0]} intervals, {coef.shape[2]} coefficients"
            )
    finally:
        kernel.close()

    arrays["source"] = np.array(
        f"JPL DE421 ({args.bsp.name}), SPK type 2 Chebyshev coefficients copied unchanged"
    )
    arrays["segments"] = np.array("; ".join(f"{n}: {c}->{t}" for n, (c, t) in SEGMENTS.items()))
    arrays["date_range"] = np.array(
        f"requested {START_ISO} .. {END_ISO} TDB; whole intervals kept; common coverage JD "
        f"{max(s for s, _ in spans):.1f} .. {min(e for _, e in spans):.1f} TDB"
    )
    arrays["frame"] = np.array(
        "ICRF/J2000 equatorial, barycentric (centre: solar-system barycentre)"
    )
    arrays["units"] = np.array(
        "coefficients in km over the interval mapped to [-1, 1]; epochs JD TDB; "
        "interval lengths in days"
    )

    args.out.parent.mkdir(parents=True, exist_ok=True)
    np.savez(args.out, **arrays)
    print(f"wrote {args.out} ({args.out.stat().st_size} bytes)")


if __name__ == "__main__":
    main()
