"""The binding's time for one pair: `dicurve.correlate` on the decoded frames as float32 arrays
(copied in, the Field's arrays made), run N times; prints each run and the median (s). The
library's time for the same calls is `cargo run --release --example correlate_timing -- REF
DEF [RUNS]` (BENCHMARKS.md, "The Python binding").

    python bench_correlate.py REF DEF [RUNS]
"""

import statistics
import sys
import time

import dicurve


def main():
    ref, de = sys.argv[1], sys.argv[2]
    runs = int(sys.argv[3]) if len(sys.argv) > 3 else 7
    r, d = dicurve.read_frame(ref).image, dicurve.read_frame(de).image
    times = []
    for k in range(runs):
        t0 = time.perf_counter()
        f = dicurve.correlate(r, d)
        t = time.perf_counter() - t0
        print(f"run {k}: {t:.4f} s ({f.valid} of {f.status.size} points ok)")
        times.append(t)
    print(f"median of {runs}: {statistics.median(times):.4f} s")


if __name__ == "__main__":
    main()
