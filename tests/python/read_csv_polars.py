"""Read a `dnnctl fly` CSV with (Python) polars and print its shape, columns and a few sums as
JSON, for the Rust test to compare with the MCAP of the same flight."""
import json
import sys

import polars as pl

df = pl.read_csv(sys.argv[1])
print(json.dumps({
    "rows": df.height,
    "columns": df.columns,
    "dtypes": [str(d) for d in df.dtypes],
    "t_s": df["t_s"].to_list(),
    "cmd_pitch_rad": df["cmd_pitch_rad"].to_list(),
    "x_m": df["x_m"].to_list(),
    "true_x_m": df["true_x_m"].to_list(),
}))
