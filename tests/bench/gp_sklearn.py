#!/usr/bin/python3
"""The scikit-learn peer of skinwbc_gp_bench (tests/bench/gp_bench.cc).

    /usr/bin/python3 tests/bench/gp_sklearn.py --data DIR [--sizes 200,500,1000,2000,4000]
                                                [--restarts 1] [--max-iterations 50]
                                                [--queries 1000]

Reads DIR/train.csv and DIR/test.csv written by skinwbc_gp_bench (the same
rows: the training set of size n is the first n rows of train.csv) and, per
n, fits scikit-learn's GaussianProcessRegressor with the model of
components/gp (Calandra eq. (8)):

    k = ConstantKernel(sigma_f^2) * RBF(length_scale = l_1..l_D) + WhiteKernel(sigma_w^2)

normalize_y=True (targets standardised with the population std, as ours),
n_restarts_optimizer = --restarts (ours: TrainOptions::restarts, both then
optimise from restarts + 1 starting points), and scikit-learn's own L-BFGS-B
call (scipy.optimize.minimize, jac=True, the kernel's bounds) with
options={"maxiter": --max-iterations}, the same cap as ours. The first start
is ours: length_scale = the population std of each input column (= 1 in
our standardised units), constant 1, noise level 0.01. Random restarts are
scikit-learn's (log-uniform within the kernel bounds, random_state=0).

Measured, as on our side (every time as wall clock and as process CPU time):
fit() time, log_marginal_likelihood_value_
(standardised targets), mean us per single-point predict() (one row at a
time, over the first --queries test rows, after 50 warm-up calls) without
and with return_std=True (eq. (10) plus the white noise: the variance of a
new observation; ours is timed with VarianceKind::kObservation), and SMSE
(MSE of the mean over var(y_test)). Also, for information, the mean computed
without predict() (see time_direct_mean). If DIR/ours_theta_<n>.csv exists, the
LML at our optimum evaluated by scikit-learn is reported too (a check that
both LML figures are on one scale).

Threads: OMP/OpenBLAS/MKL threads are set to 1 before numpy is imported, and
threadpoolctl reports which BLAS numpy loaded. Writes DIR/sklearn.csv.
"""

import argparse
import csv
import os
import sys
import time

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ[_var] = "1"

import numpy as np  # noqa: E402
import scipy  # noqa: E402
import scipy.optimize  # noqa: E402
import sklearn  # noqa: E402
from sklearn.gaussian_process import GaussianProcessRegressor  # noqa: E402
from sklearn.gaussian_process.kernels import RBF, ConstantKernel, WhiteKernel  # noqa: E402

WARMUP_QUERIES = 50


def blas_description():
    try:
        import threadpoolctl
    except ImportError:
        return "unknown (no threadpoolctl)"
    libs = [
        "%s %s (%s, %d thread%s, %s)"
        % (
            i.get("internal_api"),
            i.get("version") or "",
            i.get("architecture") or "-",
            i.get("num_threads", 0),
            "" if i.get("num_threads", 0) == 1 else "s",
            i.get("filepath"),
        )
        for i in threadpoolctl.threadpool_info()
        if i.get("user_api") == "blas"
    ]
    if libs:
        return "; ".join(libs)
    # Debian's reference BLAS (libblas3) is not one threadpoolctl knows.
    maps = open("/proc/self/maps").read().split("\n")
    paths = sorted({ln.split()[-1] for ln in maps if "libblas" in ln or "liblapack" in ln})
    return "reference/other BLAS: " + ", ".join(os.path.realpath(p) for p in paths)


def load(path):
    data = np.loadtxt(path, delimiter=",", skiprows=1)
    return data[:, :-1].copy(), data[:, -1].copy()


class CappedLbfgsb:
    """scikit-learn's default optimizer ("fmin_l_bfgs_b": scipy's L-BFGS-B with
    the kernel's bounds) with an iteration cap; records iterations and
    objective evaluations of every start."""

    def __init__(self, max_iterations):
        self.max_iterations = max_iterations
        self.runs = []

    def __call__(self, obj_func, initial_theta, bounds):
        res = scipy.optimize.minimize(
            obj_func,
            initial_theta,
            method="L-BFGS-B",
            jac=True,
            bounds=bounds,
            options={"maxiter": self.max_iterations},
        )
        self.runs.append((res.fun, res.nit, res.nfev))
        return res.x, res.fun


def time_queries(gpr, xq, queries, return_std):
    rows = xq.shape[0]
    singles = [xq[i : i + 1] for i in range(rows)]
    for i in range(WARMUP_QUERIES):
        gpr.predict(singles[i % rows], return_std=return_std)
    t0, c0 = time.perf_counter(), time.process_time()
    for i in range(queries):
        gpr.predict(singles[i % rows], return_std=return_std)
    return 1e6 * (time.perf_counter() - t0) / queries, 1e6 * (time.process_time() - c0) / queries


def time_direct_mean(gpr, xq, queries):
    """The predictive mean without predict(): scikit-learn 1.2's predict()
    also solves L v = k* when return_std=False (_gpr.py, "Alg 2.1 ... line
    5"), so its mean-only call costs O(n^2). This is the O(n) floor the
    library's own kernel allows: k(x, X_train) . alpha, un-normalised."""
    rows = xq.shape[0]
    singles = [xq[i : i + 1] for i in range(rows)]

    def mean(x1):
        return gpr._y_train_std * (gpr.kernel_(x1, gpr.X_train_) @ gpr.alpha_) + gpr._y_train_mean

    err = max(abs(float(mean(singles[i])[0]) - float(gpr.predict(singles[i])[0])) for i in range(10))
    if err > 1e-9 * (1.0 + float(np.abs(gpr._y_train_mean))):
        sys.exit("gp_sklearn.py: direct mean differs from predict() by %g" % err)
    for i in range(WARMUP_QUERIES):
        mean(singles[i % rows])
    t0, c0 = time.perf_counter(), time.process_time()
    for i in range(queries):
        mean(singles[i % rows])
    return 1e6 * (time.perf_counter() - t0) / queries, 1e6 * (time.process_time() - c0) / queries


def run_one(args, x_pool, y_pool, x_test, y_test, n):
    x, y = x_pool[:n], y_pool[:n]
    d = x.shape[1]
    kernel = ConstantKernel(1.0) * RBF(length_scale=x.std(axis=0)) + WhiteKernel(noise_level=0.01)
    opt = CappedLbfgsb(args.max_iterations)
    gpr = GaussianProcessRegressor(
        kernel=kernel,
        normalize_y=True,
        optimizer=opt,
        n_restarts_optimizer=args.restarts,
        random_state=0,
        copy_X_train=True,
    )
    t0, c0 = time.perf_counter(), time.process_time()
    gpr.fit(x, y)
    train_s, train_cpu_s = time.perf_counter() - t0, time.process_time() - c0
    lml = float(gpr.log_marginal_likelihood_value_)
    best = min(range(len(opt.runs)), key=lambda i: opt.runs[i][0])

    lml_at_ours = float("nan")
    theta_path = os.path.join(args.data, "ours_theta_%d.csv" % n)
    if os.path.exists(theta_path):
        theta = np.loadtxt(theta_path, delimiter=",").reshape(-1)
        if theta.size == d + 2:
            lml_at_ours = float(gpr.log_marginal_likelihood(theta))

    mu = gpr.predict(x_test)
    smse = float(np.mean((mu - y_test) ** 2) / np.var(y_test))
    mean_us, mean_cpu_us = time_queries(gpr, x_test, args.queries, False)
    mean_var_us, mean_var_cpu_us = time_queries(gpr, x_test, args.queries, True)
    direct_us, direct_cpu_us = time_direct_mean(gpr, x_test, args.queries)
    return {
        "n": n,
        "train_s": train_s,
        "train_cpu_s": train_cpu_s,
        "lml": lml,
        "lml_at_ours": lml_at_ours,
        "iterations": opt.runs[best][1],
        "evaluations": opt.runs[best][2],
        "total_evaluations": sum(r[2] for r in opt.runs),
        "winning_start": best,
        "mean_us": mean_us,
        "mean_cpu_us": mean_cpu_us,
        "mean_var_us": mean_var_us,
        "mean_var_cpu_us": mean_var_cpu_us,
        "mean_direct_us": direct_us,
        "mean_direct_cpu_us": direct_cpu_us,
        "smse": smse,
        "kernel": str(gpr.kernel_),
    }


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--data", required=True, help="directory written by skinwbc_gp_bench")
    ap.add_argument("--sizes", default="200,500,1000,2000,4000")
    ap.add_argument("--restarts", type=int, default=1)
    ap.add_argument("--max-iterations", type=int, default=50)
    ap.add_argument("--queries", type=int, default=1000)
    args = ap.parse_args()
    sizes = [int(s) for s in args.sizes.split(",")]

    x_pool, y_pool = load(os.path.join(args.data, "train.csv"))
    x_test, y_test = load(os.path.join(args.data, "test.csv"))
    if max(sizes) > x_pool.shape[0]:
        sys.exit("gp_sklearn.py: train.csv has %d rows, --sizes needs %d" % (x_pool.shape[0], max(sizes)))
    print(
        "gp_sklearn.py: scikit-learn %s, numpy %s, scipy %s, Python %s"
        % (sklearn.__version__, np.__version__, scipy.__version__, sys.version.split()[0])
    )
    print("BLAS: %s" % blas_description())
    print(
        "restarts %d, max L-BFGS-B iterations %d, %d timed single queries (+%d warm-up)"
        % (args.restarts, args.max_iterations, args.queries, WARMUP_QUERIES)
    )
    print(
        "%6s %15s %12s %12s %6s %6s %4s %15s %17s %10s"
        % ("n", "train s (cpu)", "LML", "LML@ours", "iter", "evals", "win", "mean us (cpu)",
           "mean+var us (cpu)", "SMSE")
    )
    sys.stdout.flush()
    fields = [
        "n", "train_s", "train_cpu_s", "lml", "lml_at_ours", "iterations", "evaluations",
        "total_evaluations", "winning_start", "mean_us", "mean_cpu_us", "mean_var_us",
        "mean_var_cpu_us", "mean_direct_us", "mean_direct_cpu_us", "smse", "kernel",
    ]
    with open(os.path.join(args.data, "sklearn.csv"), "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=fields)
        w.writeheader()
        for n in sizes:
            r = run_one(args, x_pool, y_pool, x_test, y_test, n)
            print(
                "%6d %7.3f (%5.3f) %12.4f %12.4f %6d %6d %4d %6.2f (%6.2f) %8.2f (%6.2f) %10.5f"
                % (r["n"], r["train_s"], r["train_cpu_s"], r["lml"], r["lml_at_ours"],
                   r["iterations"], r["evaluations"], r["winning_start"], r["mean_us"],
                   r["mean_cpu_us"], r["mean_var_us"], r["mean_var_cpu_us"], r["smse"])
            )
            print("       mean without predict() (k(x, X) . alpha): %.2f (%.2f) us" %
                  (r["mean_direct_us"], r["mean_direct_cpu_us"]))
            print("       kernel: %s" % r["kernel"])
            sys.stdout.flush()
            w.writerow(r)
            f.flush()


if __name__ == "__main__":
    main()
