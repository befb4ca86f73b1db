"""How well numpy work shares 2 cores through threads: the limit on adsref's band threads.

Run:  python comparisons/bench_threads.py

The same total work (a chain of float32 ufuncs like one light's Phong term, on
arrays of 2^15 .. 2^19 elements, with preallocated outputs) is run by one
thread, then split over two threads and over two processes.  Prints the
times and the speed-up of each against one thread.  numpy releases the GIL
inside each call but takes it back between calls, so with short calls the
threads queue for the GIL; processes have no GIL to share.
"""

from __future__ import annotations

import os
import time
from concurrent.futures import ProcessPoolExecutor, ThreadPoolExecutor

import numpy as np

TOTAL = 1 << 25     # elements processed per measurement, whatever the chunk size


def chain(buf: np.ndarray, out: np.ndarray, tmp: np.ndarray) -> None:
    """About 12 float32 ufunc calls, as in a dot product, a normalization and a specular power."""
    np.multiply(buf[0], buf[1], out=out)
    np.multiply(buf[1], buf[2], out=tmp)
    out += tmp
    np.multiply(buf[2], buf[0], out=tmp)
    out += tmp
    np.sqrt(out, out=out)
    np.reciprocal(out, out=out)
    np.minimum(out, 1, out=out)
    np.log2(out, out=tmp)
    tmp *= 32
    np.exp2(tmp, out=tmp)
    out += tmp


def work(args) -> float:
    size, reps = args
    rng = np.random.default_rng(0)
    buf = rng.random((3, size), dtype=np.float32) + 0.5
    out, tmp = np.empty(size, np.float32), np.empty(size, np.float32)
    chain(buf, out, tmp)
    t = time.perf_counter()
    for _ in range(reps):
        chain(buf, out, tmp)
    return time.perf_counter() - t


def main() -> None:
    print(f"{os.cpu_count()} cores, numpy {np.__version__}; the same work by 1 thread, 2 threads, 2 processes")
    print(f"{'elements per call':>18}{'1 thread ms':>13}{'2 threads ms':>14}{'speed-up':>10}{'2 procs ms':>12}{'speed-up':>10}")
    with ProcessPoolExecutor(2) as procs:
        procs.submit(work, (1 << 10, 1)).result()           # start the workers outside the timing
        for lg in (15, 16, 17, 18, 19):
            size = 1 << lg
            reps = TOTAL // size
            t = time.perf_counter()
            work((size, reps))
            one = time.perf_counter() - t
            with ThreadPoolExecutor(2) as pool:
                t = time.perf_counter()
                list(pool.map(work, [(size, reps // 2)] * 2))
                two = time.perf_counter() - t
            t = time.perf_counter()
            list(procs.map(work, [(size, reps // 2)] * 2))
            pr = time.perf_counter() - t
            print(f"{size:>18}{one * 1e3:>13.1f}{two * 1e3:>14.1f}{one / two:>10.2f}{pr * 1e3:>12.1f}{one / pr:>10.2f}")


if __name__ == "__main__":
    main()
