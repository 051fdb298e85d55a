#!/usr/bin/env python3
"""Reads a sweep's results.arrow with the official Arrow reader (pyarrow) and checks it against
results.csv cell by cell: the same columns and rows, every number equal to the CSV's text read
back as f64 or i64, empty cells null. Exits non-zero on the first difference.

    tools/check-sweep-table.py DIR     # DIR: the output folder of `pidlab sweep collect`
"""
import csv
import sys

import pyarrow as pa


def main(d: str) -> int:
    table = pa.ipc.open_file(f"{d}/results.arrow").read_all()
    with open(f"{d}/results.csv", newline="") as f:
        rows = list(csv.reader(f))
    header, body = rows[0], rows[1:]
    if table.column_names != header:
        print(f"columns differ: {table.column_names} vs {header}", file=sys.stderr)
        return 1
    if table.num_rows != len(body):
        print(f"{table.num_rows} rows in the Arrow file, {len(body)} in the CSV", file=sys.stderr)
        return 1
    for j, name in enumerate(header):
        col = table.column(name).to_pylist()
        for i, r in enumerate(body):
            v, c = col[i], r[j]
            if c == "":
                ok = v is None
            elif isinstance(v, bool):
                ok = False
            elif isinstance(v, float):
                ok = v == float(c)
            elif isinstance(v, int):
                ok = v == int(c)
            else:
                ok = v == c
            if not ok:
                print(f"row {i}, column {name}: Arrow {v!r}, CSV {c!r}", file=sys.stderr)
                return 1
    print(f"{d}/results.arrow: {table.num_rows} rows x {len(header)} columns, equal to results.csv")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1]))
