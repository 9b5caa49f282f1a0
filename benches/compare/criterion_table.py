#!/usr/bin/env python3
"""Markdown table of criterion medians: group x model.

    python3 benches/compare/criterion_table.py [target/criterion]

Reads <dir>/<group>/<id>/new/estimates.json (written by `cargo bench --bench
rmp`) and prints the median point estimate of each benchmark.
"""
import json
import sys
from pathlib import Path

GROUPS = [
    "forward_kinematics", "crb_inertia", "center_of_mass", "centroidal_momentum_matrix", "com_jacobian",
    "crb_inertia_jacobian", "crb_inertia_jacobian_double_support", "shaping_step", "reduce_mcap",
]


def fmt(ns):
    if ns >= 1e6:
        return f"{ns / 1e6:.2f} ms"
    if ns >= 1e3:
        return f"{ns / 1e3:.2f} us"
    return f"{ns:.0f} ns"


def main(root):
    root = Path(root)
    table = {}
    ids = []
    for g in GROUPS:
        for est in sorted((root / g).glob("*/new/estimates.json")):
            model = est.parent.parent.name
            table[(g, model)] = json.loads(est.read_text())["median"]["point_estimate"]
            if model not in ids:
                ids.append(model)
    ids.sort(key=lambda m: (m != "humanoid", m))
    print("| group | " + " | ".join(ids) + " |")
    print("| --- | " + " | ".join("---:" for _ in ids) + " |")
    for g in GROUPS:
        if any((g, m) in table for m in ids):
            print(f"| `{g}` | " + " | ".join(fmt(table[(g, m)]) if (g, m) in table else "-" for m in ids) + " |")


if __name__ == "__main__":
    main(sys.argv[1] if len(sys.argv) > 1 else "target/criterion")
