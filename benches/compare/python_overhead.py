"""Python call overhead and batch throughput of rmp.

    RAYON_NUM_THREADS=1 .venv/bin/python benches/compare/python_overhead.py

Prints the time of a single `m.com(q, base)` call, and the per-sample time of
`m.com_batch`, `m.crb_inertia_batch` and `m.crb_inertia_jacobian_batch` on 64
seeded configurations (the size of criterion's cycled input set) and on 2000.
With RAYON_NUM_THREADS=1 the batch figures are single-threaded and compare
directly with the criterion groups `center_of_mass`, `crb_inertia` and
`crb_inertia_jacobian` (`cargo bench --bench rmp`).
"""

import timeit

import numpy as np

import rmp


def per_call(fn, number: int, repeat: int = 7) -> tuple[float, float]:
    """(best, median) time per call over `repeat` rounds: other processes only
    slow a round down, so the best round is the headline (as in run.sh)."""
    rounds = np.array(timeit.repeat(fn, number=number, repeat=repeat)) / number
    return float(rounds.min()), float(np.median(rounds))


def main() -> None:
    m = rmp.Model.humanoid()
    rng = np.random.default_rng(0)
    limits = np.clip(m.joint_limits, -3.0, 3.0)
    q, base = np.zeros(m.nq), np.eye(4)
    best, median = per_call(lambda: m.com(q, base), number=20000)
    print(f"m.com(q, base) single call: {best * 1e6:.2f} us (median of rounds {median * 1e6:.2f} us)")
    for n in (64, 2000):
        Q = rng.uniform(limits[:, 0], limits[:, 1], size=(n, m.nq))
        bases = np.tile(np.eye(4), (n, 1, 1))
        bases[:, :3, 3] = rng.normal(size=(n, 3))
        for name, fn in [
            ("com_batch", lambda: m.com_batch(Q, bases)),
            ("crb_inertia_batch (centroidal)", lambda: m.crb_inertia_batch(Q, bases, frame="centroidal")),
            ("crb_inertia_jacobian_batch (world)", lambda: m.crb_inertia_jacobian_batch(Q, bases, frame="world")),
        ]:
            best, median = per_call(fn, number=max(1, 20000 // n))
            print(f"N={n:<5} {name:<36} {best / n * 1e6:8.3f} us per sample (median of rounds {median / n * 1e6:.3f} us)")


if __name__ == "__main__":
    main()
