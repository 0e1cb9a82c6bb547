"""Precompute the garment templates of the embedded default body.

Cutting and remeshing take 3-10 s per class; `sizer.garments.template` reads
this file instead when the body is the default one (matched by a fingerprint
of its rest mesh) and builds templates on the fly for any other body.

    python training/build_templates.py
"""

from __future__ import annotations

import argparse
import logging
import time
from pathlib import Path
from typing import Any

import numpy as np

from sizer import body, garments
from sizer.garments.template import body_fingerprint, build_geometry, geometry_arrays

logger = logging.getLogger("build_templates")


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument(
        "--out", type=Path, default=Path("src/sizer/garments/assets/default_templates.npz")
    )
    args = parser.parse_args()
    logging.basicConfig(level=logging.INFO, format="%(message)s")
    model = body.load("default", dtype="float64")
    arrays: dict[str, Any] = {"body": np.array(body_fingerprint(model))}
    for name in garments.GARMENT_CLASSES:
        started = time.perf_counter()
        geometry = build_geometry(name, model)
        arrays.update(geometry_arrays(name, geometry))
        logger.info(
            "%-12s %5d vertices %5d faces, loops %s (%.1f s)",
            name,
            len(geometry.body_indices),
            len(geometry.faces),
            sorted(geometry.boundaries),
            time.perf_counter() - started,
        )
    args.out.parent.mkdir(parents=True, exist_ok=True)
    temporary = args.out.with_suffix(".tmp.npz")
    np.savez_compressed(temporary, **arrays)
    temporary.replace(args.out)
    logger.info("wrote %s (%.1f MB)", args.out, args.out.stat().st_size / 1e6)


if __name__ == "__main__":
    main()
