"""One online control step of three axes through the Python module `dnnctl` (the default
rule), as `cargo bench -p dnnctl-ffi --bench c_step` times it through the C ABI and in Rust:
the same 120 s of errors at 100 Hz, each step called from Python. Prints JSON with the median
over 5 passes of the time per step, in us, for `step_errors` and `step` (from states).

    PYTHONPATH=SITE python bench/controller_step.py MODEL.json
"""

import json
import math
import sys
import time

import dnnctl

model = sys.argv[1]
rows = []
for k in range(12_000):
    t = k * 0.01
    s = 1.0 + 0.5 * math.sin(0.05 * t)
    e = [0.3 * s * math.sin(1.1 * t), 0.25 * s * math.cos(0.9 * t), 0.1 * math.sin(0.5 * t)]
    de = [0.33 * s * math.cos(1.1 * t), -0.225 * s * math.sin(0.9 * t), 0.05 * math.cos(0.5 * t)]
    rows.append((e, de))


def median_us(run):
    passes = []
    for _ in range(5):
        t0 = time.perf_counter()
        run()
        passes.append((time.perf_counter() - t0) / len(rows) * 1e6)
    return sorted(passes)[2]


ctl = dnnctl.OnlineController(model)
step_errors = ctl.step_errors
errors_us = median_us(lambda: [step_errors(e, de) for e, de in rows])
ctl = dnnctl.OnlineController(model)
step = ctl.step
zero = [0.0, 0.0, 0.0]
states_us = median_us(lambda: [step(zero, zero, 0.0, e, de) for e, de in rows])
print(json.dumps({"steps": len(rows), "step_errors_us": errors_us, "step_us": states_us}))
