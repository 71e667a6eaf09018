#!/usr/bin/env python3
"""Reference solutions for contact_qp_test: solves each QP instance of a file
written by the C++ test with cvxopt.solvers.qp and writes the solutions back.

    min 0.5 x'Hx + g'x  s.t.  A x >= b      (cvxopt: G = -A, h = -b)

Input (whitespace-separated numbers):
    count
    then per instance: n p, H (n rows of n), g (n), A (p rows of n), b (p)
Output, per instance: one line "status objective", one line with x (n).
Usage: qp_reference.py IN OUT. Exit 3 when cvxopt is missing (the test then
skips), 0 otherwise.
"""
import sys

try:
    import cvxopt
    from cvxopt import matrix, solvers
except ImportError:
    sys.stderr.write("qp_reference.py: cvxopt is not installed (apt-get install python3-cvxopt)\n")
    sys.exit(3)


def main():
    if len(sys.argv) != 3:
        sys.stderr.write(__doc__)
        return 2
    tokens = open(sys.argv[1]).read().split()
    pos = 0

    def take(k):
        nonlocal pos
        vals = [float(t) for t in tokens[pos:pos + k]]
        pos += k
        return vals

    solvers.options["show_progress"] = False
    solvers.options["abstol"] = 1e-12
    solvers.options["reltol"] = 1e-12
    solvers.options["feastol"] = 1e-12
    solvers.options["maxiters"] = 200
    count = int(take(1)[0])
    lines = []
    for _ in range(count):
        n, p = (int(v) for v in take(2))
        H = matrix(take(n * n), (n, n), "d").T  # row-major in the file
        g = matrix(take(n), (n, 1), "d")
        if p > 0:
            A = matrix(take(p * n), (n, p), "d").T
            b = matrix(take(p), (p, 1), "d")
            sol = solvers.qp(H, g, -A, -b)
        else:
            sol = solvers.qp(H, g)
        x = sol["x"]
        obj = 0.5 * (x.T * H * x)[0] + (g.T * x)[0]
        lines.append("%s %.17g" % (sol["status"].replace(" ", "_"), obj))
        lines.append(" ".join("%.17g" % v for v in x))
    with open(sys.argv[2], "w") as f:
        f.write("\n".join(lines) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
