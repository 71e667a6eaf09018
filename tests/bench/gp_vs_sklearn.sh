#!/usr/bin/env bash
# The GP of components/gp against scikit-learn's GaussianProcessRegressor, in
# one run, on the same data (docs/PERFORMANCE.md, "GP vs scikit-learn"):
#   1. skinwbc_gp_bench writes the data (contact torque of the Simbody arm,
#      inputs [q, F]) to CSV, trains and times our GP for every n;
#   2. tests/bench/gp_sklearn.py reads the same CSV files and does the same
#      with scikit-learn (ConstantKernel * anisotropic RBF + WhiteKernel,
#      normalize_y=True, the same number of restarts and the same L-BFGS
#      iteration cap);
#   3. one table: train s, LML, single-query µs (mean; mean + variance) and
#      SMSE, ours / scikit-learn, and the ratios.
# Both sides run single-threaded, pinned to the same CPU, back to back for
# each n (so a change in the machine's load hits both sides of one row alike).
#
# Usage: tests/bench/gp_vs_sklearn.sh [build-dir]          (default: build)
# Environment (defaults in brackets):
#   SIZES [200,500,1000,2000,4000]   RESTARTS [1]   MAX_ITERATIONS [50]
#   QUERIES [1000] timed single queries per figure   CPU [1] (taskset)
#   PEER_BLAS [openblas]: the BLAS numpy uses in the peer. "openblas" loads
#     Debian's OpenBLAS (libopenblas0-pthread) into the Python process only,
#     through LD_LIBRARY_PATH: from /usr/lib/x86_64-linux-gnu/openblas-pthread
#     if that package is installed, else from $OPENBLAS_CACHE (fetched once
#     there with `apt-get download` and unpacked with `dpkg -x`, never
#     installed: installed, it becomes the machine's libblas.so.3 and so
#     Simbody's, with its thread pool, in every sim process). "system" uses
#     whatever libblas.so.3 numpy finds (on a stock Debian 12, the reference
#     BLAS of libblas3, several times slower).
#   OUT [a new /tmp/skinwbc_gp_bench.XXXXXX]: data and result files.
set -euo pipefail
cd "$(dirname "$0")/../.."
build=${1:-build}
bin=$build/bin
sizes=${SIZES:-200,500,1000,2000,4000}
restarts=${RESTARTS:-1}
max_iterations=${MAX_ITERATIONS:-50}
queries=${QUERIES:-1000}
cpu=${CPU:-1}
peer_blas=${PEER_BLAS:-openblas}
openblas_cache=${OPENBLAS_CACHE:-/tmp/skinwbc_openblas}
out=${OUT:-$(mktemp -d /tmp/skinwbc_gp_bench.XXXXXX)}
python=/usr/bin/python3  # Debian's: the one that sees python3-sklearn

[ -x "$bin/skinwbc_gp_bench" ] || { echo "gp_vs_sklearn: no $bin/skinwbc_gp_bench (build target skinwbc_gp_bench)" >&2; exit 1; }
"$python" -c 'import sklearn' 2>/dev/null ||
  { echo "gp_vs_sklearn: $python cannot import sklearn: apt-get install python3-sklearn (scripts/install_deps.sh)" >&2; exit 1; }
mkdir -p "$out"

peer_env=()
if [ "$peer_blas" = openblas ]; then
  blas_dir=/usr/lib/x86_64-linux-gnu/openblas-pthread
  if [ ! -e "$blas_dir/libblas.so.3" ]; then
    blas_dir=$openblas_cache/root/usr/lib/x86_64-linux-gnu/openblas-pthread
    if [ ! -e "$blas_dir/libblas.so.3" ]; then
      echo "gp_vs_sklearn: fetching Debian's libopenblas0-pthread into $openblas_cache (not installed)"
      mkdir -p "$openblas_cache"
      (cd "$openblas_cache" && apt-get download libopenblas0-pthread >/dev/null 2>&1 &&
        dpkg -x libopenblas0-pthread_*.deb root) || true
    fi
  fi
  if [ -e "$blas_dir/libblas.so.3" ]; then
    peer_env=(LD_LIBRARY_PATH="$blas_dir${LD_LIBRARY_PATH:+:$LD_LIBRARY_PATH}")
  else
    echo "gp_vs_sklearn: no OpenBLAS found or fetched; the peer uses the system BLAS" >&2
  fi
elif [ "$peer_blas" != system ]; then
  echo "gp_vs_sklearn: PEER_BLAS must be openblas or system, got '$peer_blas'" >&2
  exit 2
fi

export OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 MKL_NUM_THREADS=1
pin=()
command -v taskset >/dev/null && pin=(taskset -c "$cpu")

echo "== machine: $(getconf _NPROCESSORS_ONLN) CPUs, $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | sed 's/^ //'), load $(cut -d' ' -f1-3 /proc/loadavg)"
echo "== data and results in $out; sizes $sizes, restarts $restarts, max iterations $max_iterations, $queries queries"
echo "== each n: ours (Eigen, 1 thread), then the peer (scikit-learn), back to back${pin:+, both on CPU $cpu}"
pool=$(tr , '\n' <<<"$sizes" | sort -n | tail -1)
: >"$out/ours_all.csv"
: >"$out/sklearn_all.csv"
ours_s=0 peer_s=0
for n in ${sizes//,/ }; do
  echo
  start=$(date +%s)
  "${pin[@]}" "$bin/skinwbc_gp_bench" --out "$out" --sizes "$n" --pool "$pool" --restarts "$restarts" \
    --max-iterations "$max_iterations" --queries "$queries" | sed 's/^/ours: /'
  ours_s=$(( ours_s + $(date +%s) - start ))
  start=$(date +%s)
  env "${peer_env[@]}" "${pin[@]}" "$python" tests/bench/gp_sklearn.py --data "$out" --sizes "$n" \
    --restarts "$restarts" --max-iterations "$max_iterations" --queries "$queries" |
    tee "$out/sklearn.log" | sed 's/^/peer: /'
  peer_s=$(( peer_s + $(date +%s) - start ))
  [ -s "$out/ours_all.csv" ] || head -1 "$out/ours.csv" >"$out/ours_all.csv"
  [ -s "$out/sklearn_all.csv" ] || head -1 "$out/sklearn.csv" >"$out/sklearn_all.csv"
  tail -n +2 "$out/ours.csv" >>"$out/ours_all.csv"
  tail -n +2 "$out/sklearn.csv" >>"$out/sklearn_all.csv"
done
blas=$(sed -n 's/^BLAS: //p' "$out/sklearn.log")
echo
echo "== GP vs scikit-learn (wall: ours ${ours_s} s, peer ${peer_s} s; peer BLAS: $blas)"
echo "   ratio = scikit-learn / ours (> 1: ours is faster); LML of the standardised targets, nats."
echo "   Times first as CPU time of the (single-threaded) process, then as wall clock: equal on an"
echo "   idle machine; on a shared one CPU time is what is left of each side's own cost."
# Verdict tolerances: two optimisers that reach the same optimum agree to
# rounding, not bit for bit.
awk -F, -v lml_tol=0.01 -v smse_tol=0.001 '
  FNR == 1 { for (i = 1; i <= NF; ++i) col[FILENAME, $i] = i; next }
  function v(name) { return $(col[FILENAME, name]) }
  FILENAME ~ /ours_all.csv$/ {
    n = v("n"); order[++k] = n
    o["train", n] = v("train_cpu_s"); o["train_wall", n] = v("train_s"); o["lml", n] = v("lml")
    o["mean", n] = v("mean_cpu_us"); o["mean_wall", n] = v("mean_us")
    o["var", n] = v("mean_var_cpu_us"); o["var_wall", n] = v("mean_var_us"); o["smse", n] = v("smse")
    next
  }
  {
    n = v("n"); have[n] = 1
    s["train", n] = v("train_cpu_s"); s["train_wall", n] = v("train_s"); s["lml", n] = v("lml")
    s["mean", n] = v("mean_cpu_us"); s["mean_wall", n] = v("mean_us")
    s["var", n] = v("mean_var_cpu_us"); s["var_wall", n] = v("mean_var_us"); s["smse", n] = v("smse")
    s["check", n] = v("lml_at_ours"); s["direct", n] = v("mean_direct_cpu_us"); s["direct_wall", n] = v("mean_direct_us")
  }
  function table(sfx, title,   i, n, rt, rm, rv, lose) {
    print ""
    print title
    printf "%6s | %9s %9s %7s | %11s %11s %8s | %8s %8s %7s %8s | %9s %9s %7s | %8s %8s | %9s\n",
      "n", "train s", "sklearn", "ratio", "LML ours", "sklearn", "diff", "mean us", "sklearn", "ratio",
      "(direct)", "m+var us", "sklearn", "ratio", "SMSE", "sklearn", "LML check"
    lose = ""
    for (i = 1; i <= k; ++i) {
      n = order[i]
      if (!(n in have)) { printf "%6s | (no scikit-learn result)\n", n; lose = lose " n=" n; continue }
      rt = s["train" sfx, n] / o["train" sfx, n]; rm = s["mean" sfx, n] / o["mean" sfx, n]
      rv = s["var" sfx, n] / o["var" sfx, n]
      printf "%6d | %9.3f %9.3f %6.1fx | %11.4f %11.4f %+8.4f | %8.2f %8.2f %6.1fx %8.2f | %9.2f %9.2f %6.2fx | %8.5f %8.5f | %+9.1e\n",
        n, o["train" sfx, n], s["train" sfx, n], rt, o["lml", n], s["lml", n], o["lml", n] - s["lml", n],
        o["mean" sfx, n], s["mean" sfx, n], rm, s["direct" sfx, n], o["var" sfx, n], s["var" sfx, n], rv,
        o["smse", n], s["smse", n], s["check", n] - o["lml", n]
      if (rt <= 1) lose = lose " train(n=" n ")"
      if (rm <= 1) lose = lose " mean(n=" n ")"
      if (rv <= 1) lose = lose " mean+var(n=" n ")"
    }
    print "verdict (" (sfx == "" ? "CPU time" : "wall clock") "), faster on every figure: " (lose == "" ? "yes" : "NO, slower or equal on" lose)
  }
  END {
    table("", "-- CPU time")
    table("_wall", "-- wall clock")
    worse = ""
    for (i = 1; i <= k; ++i) {
      n = order[i]
      if (!(n in have)) continue
      if (o["lml", n] < s["lml", n] - lml_tol) worse = worse " LML(n=" n ")"
      if (o["smse", n] > s["smse", n] * (1 + smse_tol)) worse = worse " SMSE(n=" n ")"
    }
    print ""
    print "LML check: scikit-learn'"'"'s LML at our hyperparameters minus ours (same scale if ~0)"
    print "(direct): scikit-learn'"'"'s mean as k(x, X) . alpha without predict(), which in 1.2 also solves"
    print "          with L when only the mean is asked for; informational, not in the verdict"
    print "verdict, no worse in LML (tol " lml_tol " nats) and SMSE (tol " smse_tol * 100 " %): " (worse == "" ? "yes" : "NO, worse on" worse)
  }' "$out/ours_all.csv" "$out/sklearn_all.csv"
