"""Checks that two trajectory CSVs (step,id,x,y,theta) hold the same rows, with every float
within TOL: `python3 same_trajectory.py A B TOL`.

numpy's float64 `exp`, `sin` and `cos` take different code paths on different CPUs (SVML on
AVX-512, its own kernels on AVX2), so `seed.py` run on another machine can differ from the
committed goldens in the last bits: 1.1e-12 on a CPU without AVX-512 against goldens written
on one with it. The goldens are held to the seed at 1e-9, so a drift far below that is not a
change of the reference; anything else is.
"""

import csv
import sys


def main() -> int:
    a_path, b_path, tol = sys.argv[1], sys.argv[2], float(sys.argv[3])
    with open(a_path, newline="") as fa, open(b_path, newline="") as fb:
        a, b = list(csv.reader(fa)), list(csv.reader(fb))
    if a[:1] != b[:1] or len(a) != len(b):
        print(f"{a_path} and {b_path} differ in header or length ({len(a)} and {len(b)} lines)")
        return 1
    worst = 0.0
    for line, (ra, rb) in enumerate(zip(a[1:], b[1:]), start=2):
        if len(ra) != len(rb) or ra[:2] != rb[:2]:
            print(f"line {line}: {ra} against {rb}")
            return 1
        for x, y in zip(ra[2:], rb[2:]):
            d = abs(float(x) - float(y))
            worst = max(worst, d)
            if not d <= tol:
                print(f"line {line}: {x} against {y}, {d:.3e} apart, more than {tol:g}")
                return 1
    print(f"{b_path}: largest difference {worst:.3e} (at most {tol:g})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
