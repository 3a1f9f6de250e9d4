"""The exact CSV text of the compiled formatter against pyarrow's, byte for byte, on
many values (a check beyond the tests' examples).

    python benchmarks/check_csv_text.py [--seed 1] [--rounds 5]

Each round writes six columns of 1,000,000 float64 through
``imekf.io.tables._formatted`` (the compiled shortest round trip, the values it leaves
as pyarrow's text) and compares the text with ``pyarrow.compute.cast(values,
string)``, the text pyarrow's CSV writer writes: any bits; uniform values at every
decade from 1e-8 to 1e12; decimals of up to 17 digits divided by 10**0 to 10**22;
their neighbours up to 3 floats away; cumulative sums of random steps (time stamps);
normal values. Prints the values checked and the mismatches (with the first ones).
"""

from __future__ import annotations

import argparse

import numpy as np
import pyarrow as pa
import pyarrow.compute as pc

from imekf.io import tables

N = 1_000_000


def mismatches(x: np.ndarray) -> list[tuple[float, str, str]]:
    """(value, compiled text, pyarrow's text) of the values whose texts differ."""
    got, _ = tables._formatted(x[None, :].copy(), 0, len(x), np.zeros(1, np.int64), {0: None})
    mine = bytes(got).decode().split("\n")[:-1]
    want = pc.cast(pa.array(x), pa.string()).to_pylist()
    return [(float(v), a, b) for v, a, b in zip(x, mine, want, strict=True) if a != b]


def columns(rng: np.random.Generator) -> list[np.ndarray]:
    decimals = rng.integers(1, 10**15, N) / 10.0 ** rng.integers(0, 23, N)
    return [
        rng.integers(0, 2**64, N, dtype=np.uint64, endpoint=False).view(np.float64),
        rng.uniform(-1, 1, N) * 10.0 ** rng.integers(-8, 12, N),
        rng.integers(-10**17, 10**17, N) / 10.0 ** rng.integers(0, 23, N),
        (decimals.view(np.int64) + rng.integers(-3, 4, N)).view(np.float64),
        np.cumsum(rng.uniform(0, 1e-3, N)),
        rng.normal(0, 1, N) * 1e3,
    ]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--rounds", type=int, default=5)
    args = parser.parse_args()
    rng = np.random.default_rng(args.seed)
    total, bad = 0, []
    for _ in range(args.rounds):
        for x in columns(rng):
            total += len(x)
            bad += mismatches(x)
    print(f"checked {total} values, {len(bad)} texts differ from pyarrow's"
          + (f"; first: {bad[:5]}" if bad else ""))
    raise SystemExit(1 if bad else 0)


if __name__ == "__main__":
    main()
