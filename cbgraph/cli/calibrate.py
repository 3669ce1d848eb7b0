"""`cbgraph calibrate`: fit a monocular model to (sh_px, distance_m) pairs, write a config."""

from __future__ import annotations

import argparse
import csv
import dataclasses
import math
from pathlib import Path
from typing import Any

from cbgraph.cli.options import add_config_option

__all__ = ["read_pairs", "register", "run"]


def register(sub: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    p = sub.add_parser(
        "calibrate",
        help="fit the pinhole or paper monocular model to frames with ground truth",
        description="Fit frontend.monocular to PAIRS.csv (columns sh_px,distance_m and, for the "
        "pinhole model, fx_px unless --fx is given) and write the fitted section to CFG.yaml.",
    )
    p.add_argument("--input", type=Path, required=True, help="CSV with sh_px,distance_m[,fx_px]")
    p.add_argument("--model", choices=("pinhole", "paper"), required=True)
    p.add_argument("--output", type=Path, required=True, help="YAML to write (frontend.monocular)")
    p.add_argument("--fx", type=float, default=None, help="focal length of the pairs, px")
    add_config_option(p, "base config")
    p.set_defaults(func=run)


def read_pairs(path: Path) -> tuple[list[float], list[float], list[float] | None]:
    """sh_px, distance_m and (if the column exists) fx_px from a CSV; errors name the row."""
    from cbgraph.errors import InputError

    try:
        handle = open(path, newline="", encoding="utf-8")  # noqa: SIM115 (closed by `with` below)
    except OSError as exc:
        raise InputError(f"{path}: cannot read: {exc.strerror or exc}") from exc
    with handle:
        reader = csv.DictReader(handle)
        cols = reader.fieldnames or []
        for need in ("sh_px", "distance_m"):
            if need not in cols:
                raise InputError(
                    f"{path}: missing column '{need}' (have: {', '.join(cols) or 'none'})"
                )
        has_fx = "fx_px" in cols
        sh, dist, fx = [], [], []
        for line, row in enumerate(reader, start=2):
            try:
                values = [float(row["sh_px"]), float(row["distance_m"])]
                if has_fx:
                    values.append(float(row["fx_px"]))
            except (TypeError, ValueError):
                raise InputError(f"{path}: line {line}: not a number in {dict(row)}") from None
            if not all(math.isfinite(v) and v > 0 for v in values):
                raise InputError(
                    f"{path}: line {line}: values must be positive numbers, got {dict(row)}"
                )
            sh.append(values[0])
            dist.append(values[1])
            if has_fx:
                fx.append(values[2])
    if not sh:
        raise InputError(f"{path}: no data rows")
    return sh, dist, (fx if has_fx else None)


def run(args: argparse.Namespace) -> int:
    import yaml

    from cbgraph.config import EXTENDS_KEY, load_config
    from cbgraph.errors import InputError
    from cbgraph.frontend.monocular import fit_paper, fit_pinhole
    from cbgraph.io.atomic import write_text_atomic
    from cbgraph.paths import CONFIG_DIR

    base_config = load_config(args.config)
    base = base_config.frontend.monocular
    sh, dist, fx_col = read_pairs(args.input)
    section: dict[str, Any]
    if args.model == "pinhole":
        fx: Any = args.fx if args.fx is not None else fx_col
        if fx is None:
            raise InputError(f"{args.input}: the pinhole fit needs --fx or an fx_px column")
        fit = fit_pinhole(sh, dist, fx, base.pinhole)
        pinhole = dataclasses.asdict(fit.config)
        pinhole["sh_length_m"] = round(fit.config.sh_length_m, 5)
        section = {"kind": "pinhole", "pinhole": pinhole}
        print(
            f"pinhole: sh_length_m = {fit.config.sh_length_m:.4f} m from {fit.n} pairs, "
            f"residual RMS {fit.rms_m:.3f} m"
        )
    else:
        pfit = fit_paper(sh, dist, base.paper, fx_px=args.fx)
        c = pfit.config
        # Every key of the fitted model (reference_fx_px and the sigmas too), so that the
        # file means the same whatever the config it extends says.
        section = {"kind": "paper", "paper": dataclasses.asdict(c)}
        kept = (
            f"; kept the base {' and '.join(pfit.kept)} branch (fewer than 4 pairs)"
            if pfit.kept
            else ""
        )
        print(
            f"paper: low {c.low}, high {c.high} from {pfit.n} pairs, residual RMS "
            f"{pfit.rms_m:.3f} m{kept}"
        )
    # The written file builds on the config it was fitted from, by shipped name or path.
    base_file = Path(base_config.source_file).resolve()
    shipped = base_file.parent == CONFIG_DIR.resolve()
    extends = base_file.stem if shipped else str(base_file)
    text = f"# written by cbgraph calibrate from {args.input}\n" + yaml.safe_dump(
        {EXTENDS_KEY: extends, "frontend": {"monocular": section}}, sort_keys=False
    )
    write_text_atomic(args.output, text)
    print(f"wrote {args.output}")
    return 0
