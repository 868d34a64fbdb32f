"""The numpy / scipy baseline of the scoring bench (crates/core/benches/scoring.rs).

The bench writes the world it has just scored into a folder and runs this script with the
venv of scripts/bench_env.sh:

    python scoring_baseline.py FOLDER REPS [--dense]

FOLDER holds little-endian raw arrays: `shape` (u64 n, m, nnz), `rows` and `cols` (u32, the
entries of Q), `q` (u16, qualities in 1/10000 units) and `d` (u16, distinctiveness in 1/10000
units). The script builds Q (n x m, float64, qualities / 10000) and D, then times REPS runs of
- numpy's dense BLAS product `S = (Q * D) @ Q.T` (Q diag(D) Q^T without forming diag(D); with
  `--dense` only, since Q is n m 8 bytes), and
- scipy's sparse product `S = Q @ diags(D) @ Q.T` on a CSR matrix,
and prints one JSON line: the medians in seconds (wall, and CPU of the whole process from
`time.process_time`), numpy's GFLOP/s (2 n^2 m flops), the BLAS it uses, and a checksum of S
(sum of all entries). The bench runs it twice: with the BLAS's default threads (wall times) and
with OPENBLAS_NUM_THREADS=1 (CPU times, set beside navchain's 1-thread CPU time).
"""

import json
import os
import statistics
import sys
import time

import numpy as np
import scipy
import scipy.sparse as sp


def load(folder):
    n, m, nnz = np.fromfile(os.path.join(folder, "shape"), dtype="<u8").tolist()
    rows = np.fromfile(os.path.join(folder, "rows"), dtype="<u4")
    cols = np.fromfile(os.path.join(folder, "cols"), dtype="<u4")
    q = np.fromfile(os.path.join(folder, "q"), dtype="<u2").astype(np.float64) / 10000.0
    d = np.fromfile(os.path.join(folder, "d"), dtype="<u2").astype(np.float64) / 10000.0
    assert len(rows) == len(cols) == len(q) == nnz and len(d) == m
    return n, m, rows, cols, q, d


def median_time(reps, f):
    """Median wall time and median CPU time of the process (all its threads) over reps runs."""
    walls, cpus = [], []
    result = None
    for _ in range(reps):
        start, cpu = time.perf_counter(), time.process_time()
        result = f()
        walls.append(time.perf_counter() - start)
        cpus.append(time.process_time() - cpu)
    return statistics.median(walls), statistics.median(cpus), result


def blas_info():
    try:
        from threadpoolctl import threadpool_info  # optional, not installed by bench_env.sh

        info = threadpool_info()
        return ", ".join(f"{i.get('internal_api')} {i.get('num_threads')} threads" for i in info)
    except ImportError:
        pass
    try:
        cfg = np.show_config(mode="dicts")
        blas = cfg.get("Build Dependencies", {}).get("blas", {})
        return f"{blas.get('name', '?')} {blas.get('version', '')}".strip()
    except Exception:  # noqa: BLE001 - informational only
        return "?"


def main():
    folder, reps = sys.argv[1], int(sys.argv[2])
    dense = "--dense" in sys.argv[3:]
    n, m, rows, cols, q, d = load(folder)
    out = {
        "numpy": np.__version__,
        "scipy": scipy.__version__,
        "blas": blas_info(),
        "cpus": os.cpu_count(),
        "n": n,
        "m": m,
        "nnz": int(len(q)),
    }
    qs = sp.csr_matrix((q, (rows, cols)), shape=(n, m))
    dd = sp.diags(d)
    t, cpu, s = median_time(reps, lambda: qs @ dd @ qs.T)
    out["scipy_sparse_s"] = t
    out["scipy_sparse_cpu_s"] = cpu
    out["scipy_sum"] = float(s.sum())
    if dense:
        qd = qs.toarray()
        t, cpu, s = median_time(reps, lambda: (qd * d) @ qd.T)
        out["numpy_dense_s"] = t
        out["numpy_dense_cpu_s"] = cpu
        out["numpy_gflops"] = 2.0 * n * n * m / t / 1e9
        out["numpy_sum"] = float(s.sum())
    print(json.dumps(out))


if __name__ == "__main__":
    main()
