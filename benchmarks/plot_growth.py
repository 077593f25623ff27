"""Draw the recognizer's growth in K: time per query against K = M*N, log axes.

Reads the measured numbers of docs/benchmarks.md's growth table from
docs/benchmarks/growth.csv (lines starting with ``#`` say where they came from; nothing here is
measured or computed anew) and writes docs/benchmarks/growth.png: ms per query and its three
phases (the pass over T, the candidates' secular-equation updates, their core products) as
measured, and the cost model's prediction (fitted on K <= 300; K = 1000 lies outside the fit).

    python benchmarks/plot_growth.py [--csv docs/benchmarks/growth.csv] [--out docs/benchmarks/growth.png]
"""

from __future__ import annotations

import argparse
import csv
import pathlib

_ROOT = pathlib.Path(__file__).resolve().parents[1]
_COLUMNS = ("K", "ms_per_query", "pass_ms", "updates_ms", "products_ms", "model_ms")


def read_growth(path: pathlib.Path) -> dict:
    """Column name -> list of floats, for the columns the plot needs."""
    with open(path, newline="") as f:
        rows = list(csv.DictReader(line for line in f if not line.startswith("#")))
    if not rows:
        raise ValueError(f"{path}: no rows")
    missing = [c for c in _COLUMNS if c not in rows[0]]
    if missing:
        raise ValueError(f"{path}: missing columns {missing}")
    out = {}
    for c in _COLUMNS:
        values = []
        for line, row in enumerate(rows, start=2):
            try:
                values.append(float(row[c]))
            except ValueError:
                raise ValueError(f"{path}: row {line}: {c} = {row[c]!r} is not a number") from None
        out[c] = values
    return out


def plot(data: dict, out: pathlib.Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    k = data["K"]
    fig, ax = plt.subplots(figsize=(6.4, 4.4), dpi=100)
    ax.plot(k, data["ms_per_query"], "o-", color="black", label="ms per query (best of the calls)")
    ax.plot(k, data["updates_ms"], "s-", color="tab:blue", label="updates (secular solves)")
    ax.plot(k, data["products_ms"], "^-", color="tab:orange", label="core products")
    ax.plot(k, data["pass_ms"], "v-", color="tab:green", label="pass over T")
    ax.plot(k, data["model_ms"], "--", color="gray", label="cost model (fitted on K <= 300)")
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("K = M N (candidates), T = 18000")
    ax.set_ylabel("ms per query")
    ax.set_title("The paper's recognizer, fast path: growth in K (machine A)")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    out.parent.mkdir(parents=True, exist_ok=True)
    # metadata without the software version, so a re-run with the same numbers gives the same file
    fig.savefig(out, metadata={"Software": None})
    plt.close(fig)


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--csv", type=pathlib.Path, default=_ROOT / "docs/benchmarks/growth.csv")
    p.add_argument("--out", type=pathlib.Path, default=_ROOT / "docs/benchmarks/growth.png")
    args = p.parse_args(argv)
    plot(read_growth(args.csv), args.out)
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
