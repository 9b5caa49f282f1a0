#!/usr/bin/env python3
"""Ratio tables from the raw output of benches/compare/run.sh.

Input lines (prefixed ``ROUND <k>`` by run.sh):
  CHECK <side> <model> <what> <values...>
  RESULT <side> <model> <algo> <median ns> <min ns> <batches> <calls/batch>
Sides: ``rmp``, ``pin_hdr`` (header-only harness), ``pin_lib`` (wheel's
precompiled instantiations). Pinocchio's time per algorithm is the faster of
its two builds. Each side's time is its per-round median (median over
batches of time per call); across rounds the best (lowest) per-round median
is the headline, because load from other processes on a shared machine only
ever slows a round down, and both sides get the same treatment. The ratio of
the medians over rounds is printed beside it.

Exits 1 when the CHECK values of the two sides disagree (not the same robot
or not the same configurations).
"""
import statistics
import sys
from collections import defaultdict

# (label, our algo, Pinocchio algo, goal, kind): kind "le" means
# ours / Pinocchio <= goal; "ge_inv" means Pinocchio / ours >= goal.
ROWS = [
    ("forward kinematics", "fk", "fk", 1.0, "le"),
    ("centroidal CRB inertia + CoM vs `ccrba`", "crb_com", "ccrba", 0.8, "le"),
    ("centroidal momentum matrix vs `computeCentroidalMap`", "cmm", "cmm", 1.0, "le"),
    ("CoM Jacobian vs `jacobianCenterOfMass`", "com_jac", "com_jac", 1.0, "le"),
    ("9 x (6+n) CRB inertia Jacobian vs one `ccrba`", "crb_jac", "ccrba", 1.5, "le"),
    ("9 x (6+n) CRB inertia Jacobian vs FD of `ccrba` (2(6+n) calls)", "crb_jac", "ccrba_fd", 25.0, "ge_inv"),
    # crba fills the upper triangle only; ours the whole matrix.
    ("mass matrix vs `crba`", "mass_matrix", "crba", 1.0, "le"),
    ("bias forces vs `rnea(q, v, 0)`", "bias_forces", "rnea", 1.0, "le"),
]


def fmt_ns(ns):
    return f"{ns / 1000:.2f} us" if ns < 1e6 else f"{ns / 1e6:.2f} ms"


def main(path):
    times = defaultdict(list)  # (side, model, algo) -> [median per round]
    checks = defaultdict(dict)  # model -> side -> what -> values (round 1)
    header = []
    models = []
    for line in open(path):
        parts = line.split()
        if not parts:
            continue
        if parts[0] in ("MACHINE", "LOAD", "LOAD_END", "TOOLS"):
            header.append(line.strip())
            continue
        if parts[0] == "ROUND":
            parts = parts[2:]
        if parts[0] == "RESULT":
            side, model, algo = parts[1:4]
            times[(side, model, algo)].append(float(parts[4]))
            if model not in models:
                models.append(model)
        elif parts[0] == "CHECK":
            side, model, what = parts[1:4]
            checks[model].setdefault(side, {}).setdefault(what, [float(x) for x in parts[4:]])

    ok = True
    out = []
    for h in header:
        out.append(f"<!-- {h} -->")
    for model in models:
        # Consistency of the two sides at configuration 0.
        ours = checks[model].get("rmp", {})
        for side in ("pin_hdr", "pin_lib"):
            theirs = checks[model].get(side, {})
            for what, a in ours.items():
                b = theirs.get(what)
                if b is None:
                    continue
                # FD norms carry ~1e-9 relative error; the rest is exact to rounding.
                tol = 1e-6 if what == "dIg_norm" else 1e-9
                for x, y in zip(a, b):
                    if abs(x - y) > tol * max(1.0, abs(x), abs(y)):
                        ok = False
                        print(f"CHECK MISMATCH {model} {side} {what}: rmp {a} vs {b}", file=sys.stderr)

        def t(side, algo, agg=min):
            v = times.get((side, model, algo))
            return agg(v) if v else None

        def pin(algo, agg=min):
            vals = [x for x in (t("pin_hdr", algo, agg), t("pin_lib", algo, agg)) if x is not None]
            return min(vals) if vals else None

        nv = int(ours.get("nv", [0])[0]) if ours else 0
        rounds = max((len(v) for k, v in times.items() if k[1] == model), default=0)
        out.append("")
        out.append(f"### {model} (nv = 6 + {nv - 6}, {rounds} rounds)")
        out.append("")
        out.append("| ours | ours (median) | Pinocchio (median; hdr / lib) | ratio | ratio, median of rounds | goal | |")
        out.append("| --- | ---: | ---: | ---: | ---: | --- | --- |")
        for label, a, b, goal, kind in ROWS:
            mine, theirs = t("rmp", a), pin(b)
            if mine is None or theirs is None:
                out.append(f"| {label} | - | - | - | - | - | not measured |")
                continue
            detail = " / ".join(fmt_ns(x) if x is not None else "-" for x in (t("pin_hdr", b), t("pin_lib", b)))
            mine_med, theirs_med = t("rmp", a, statistics.median), pin(b, statistics.median)
            if kind == "le":
                ratio, ratio_med = mine / theirs, mine_med / theirs_med
                passed = ratio <= goal
                r, rm, g = f"{ratio:.2f}x", f"{ratio_med:.2f}x", f"<= {goal:g}x"
            else:
                ratio, ratio_med = theirs / mine, theirs_med / mine_med
                passed = ratio >= goal
                r, rm, g = f"{ratio:.0f}x faster", f"{ratio_med:.0f}x faster", f">= {goal:g}x faster"
            out.append(f"| {label} | {fmt_ns(mine)} | {fmt_ns(theirs)} ({detail}) | {r} | {rm} | {g} | {'PASS' if passed else 'FAIL'} |")
    # Ours only: algorithms without a Pinocchio counterpart.
    extra = sorted({k[2] for k in times if k[0] == "rmp"} - {r[1] for r in ROWS})
    if extra:
        out.append("")
        out.append("### ours only (no Pinocchio counterpart)")
        out.append("")
        out.append("| algorithm | " + " | ".join(models) + " |")
        out.append("| --- | " + " | ".join("---:" for _ in models) + " |")
        for algo in extra:
            cells = []
            for model in models:
                v = times.get(("rmp", model, algo))
                cells.append(f"{fmt_ns(min(v))} ({fmt_ns(statistics.median(v))})" if v else "-")
            out.append(f"| `{algo}` best round (median of rounds) | " + " | ".join(cells) + " |")
    if not ok:
        out.append("")
        out.append("**CHECK MISMATCH: the two sides did not compute the same values; ratios are meaningless.**")
    print("\n".join(out))
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main(sys.argv[1]))
