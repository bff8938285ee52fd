#!/usr/bin/env python3
"""Generator for the SO(3) coefficient functions A..F of t = |w| (see docs/so3.md).

  A = sin t / t                                B = (1 - cos t) / t^2
  C = (t cos t - sin t) / t^3                  D = (2 cos t - 2 + t sin t) / t^4
  E = (8 + (t^2 - 8) cos t - 5 t sin t) / t^6  F = (3 t cos t + (t^2 - 3) sin t) / t^5

Two outputs, both reproducible from this script alone (python3 with sympy and mpmath):

  --cpp   the Taylor coefficients (in t^2) of each function, derived with sympy, truncated where
          the first omitted term is below 2^-56 of the function's value at the branch switch,
          printed as correctly rounded C++ literals for src/math/so3_coefficients.cpp.
  --csv   tests/data/so3_coefficients_reference.csv: the six functions at ~3200 values of t in
          [0, 2 pi] (t = 0, log-spaced from 1e-8 to 1, uniform, a few ulps around every branch
          switch, around the roots), computed with mpmath at 200 digits, written with 21
          significant digits.

The switch points below are the ones src/math/so3_coefficients.cpp uses; they were chosen by
measuring the error of both branches of every function (docs/so3.md). The tests do not need
python.
"""

import argparse
import functools
import math
import sys

import mpmath as mp
import sympy as sp

# Series below the switch, closed form at and above it (src/math/so3_coefficients.cpp).
SWITCH = {"A": 1.0, "B": 2.0, "C": 2.5, "D": 3.0, "E": 3.5, "F": 2.5}
# The closed forms of B and D change form where cos t changes sign (t = 3 pi / 2 on [2, 2 pi]).
SUB_SWITCHES = [1.5 * math.pi]
# The sweep is dense around the roots of A (pi), C and F (roots(), below). B and D vanish at
# 2 pi, the end of the sweep; E has no root in [0, 2 pi].

T = sp.Symbol("t")
EXPRESSIONS = {
    "A": sp.sin(T) / T,
    "B": (1 - sp.cos(T)) / T**2,
    "C": (T * sp.cos(T) - sp.sin(T)) / T**3,
    "D": (2 * sp.cos(T) - 2 + T * sp.sin(T)) / T**4,
    "E": (8 + (T**2 - 8) * sp.cos(T) - 5 * T * sp.sin(T)) / T**6,
    "F": (3 * T * sp.cos(T) + (T**2 - 3) * sp.sin(T)) / T**5,
}
MAX_TERMS = 24


@functools.cache
def taylor_coefficients(name):
    """Exact rational coefficients c_n of X(t) = sum_n c_n t^(2n), n < MAX_TERMS (sympy)."""
    poly = sp.Poly(sp.series(EXPRESSIONS[name], T, 0, 2 * MAX_TERMS).removeO(), T)
    coefficients = []
    for n in range(MAX_TERMS):
        assert poly.coeff_monomial(T ** (2 * n + 1)) == 0
        coefficients.append(sp.Rational(poly.coeff_monomial(T ** (2 * n))))
    return coefficients


def value(name, t):
    """X(t) at 200 digits; the closed forms lose at most ~6 * 8 = 48 digits for t >= 1e-8."""
    with mp.workdps(200):
        t = mp.mpf(t)
        if t == 0:
            c0 = taylor_coefficients(name)[0]
            return mp.mpf(c0.p) / c0.q
        s, c = mp.sin(t), mp.cos(t)
        return {
            "A": s / t,
            "B": (1 - c) / t**2,
            "C": (t * c - s) / t**3,
            "D": (2 * c - 2 + t * s) / t**4,
            "E": (8 + (t**2 - 8) * c - 5 * t * s) / t**6,
            "F": (3 * t * c + (t**2 - 3) * s) / t**5,
        }[name]


def series_value(name, t):
    with mp.workdps(200):
        return sum(mp.mpf(c.p) / c.q * mp.mpf(t) ** (2 * n)
                   for n, c in enumerate(taylor_coefficients(name)))


def term_count(name):
    """Smallest N such that the first omitted term at the switch is below 2^-56 |X(switch)|."""
    t = mp.mpf(SWITCH[name])
    target = abs(value(name, t)) * mp.mpf(2) ** -56
    for n, c in enumerate(taylor_coefficients(name)):
        if abs(mp.mpf(c.p) / c.q) * t ** (2 * n) < target:
            return n
    raise RuntimeError(f"{name}: more than {MAX_TERMS} terms needed")


def double_literal(x):
    """Shortest decimal literal that round-trips to the double nearest x."""
    d = float(mp.mpf(x.p) / x.q) if isinstance(x, sp.Rational) else float(x)
    text = repr(d)
    return text if ("." in text or "e" in text) else text + ".0"


def print_cpp():
    for name in "ABCDEF":
        n = term_count(name)
        print(f"constexpr double kSwitch{name} = {SWITCH[name]};")
        print(f"constexpr std::array<double, {n}> kSeries{name} = {{")
        for c in taylor_coefficients(name)[:n]:
            print(f"    {double_literal(c)},  // {c}")
        print("};")


@functools.cache
def roots():
    """Roots of A, C and F in (0, 2 pi), at 200 digits."""
    with mp.workdps(200):
        return {name: mp.findroot(lambda t: value(name, t), mp.mpf(guess))
                for name, guess in (("A", "3.14"), ("C", "4.49"), ("F", "5.76"))}


def ulp_neighbours(x, count):
    below, above, points = x, x, [x]
    for _ in range(count):
        below, above = math.nextafter(below, -math.inf), math.nextafter(above, math.inf)
        points += [below, above]
    return points


def sweep_points():
    points = {0.0}
    points.update(10.0 ** (-8 + 8 * k / 1000) for k in range(1001))
    points.update(2 * math.pi * k / 2000 for k in range(1, 2001))
    points.add(2 * math.pi)
    for switch in list(SWITCH.values()) + SUB_SWITCHES:
        points.update(ulp_neighbours(switch, 4))
        points.update(switch + d for d in (-1e-6, -1e-9, -1e-12, 1e-12, 1e-9, 1e-6))
    for root in roots().values():
        r = float(root)
        points.update(ulp_neighbours(r, 2))
        points.update(r + sign * 10.0 ** -k for k in range(1, 13) for sign in (-1, 1))
    return sorted(p for p in points if 0 <= p <= 2 * math.pi)


def write_csv(path):
    with open(path, "w") as out:
        out.write("# SO(3) coefficient functions A..F of t (docs/so3.md), generated by "
                  "tools/gen_so3_coefficients.py --csv;\n")
        out.write("# t is exact (shortest round-trip decimal of a double); the values are the "
                  "exact function values at that t to 21 significant digits.\n")
        out.write("t,A,B,C,D,E,F\n")
        for t in sweep_points():
            row = [repr(t)] + [mp.nstr(value(name, t), 21, min_fixed=1, max_fixed=0)
                               for name in "ABCDEF"]
            out.write(",".join(row) + "\n")


def self_check():
    """The closed forms of the Taylor coefficients and series vs closed forms at a few points."""
    f = math.factorial
    closed = {
        "A": lambda n: sp.Rational((-1) ** n, f(2 * n + 1)),
        "B": lambda n: sp.Rational((-1) ** n, f(2 * n + 2)),
        "C": lambda n: sp.Rational((-1) ** (n + 1) * (2 * n + 2), f(2 * n + 3)),
        "D": lambda n: sp.Rational((-1) ** (n + 1) * (2 * n + 2), f(2 * n + 4)),
        "E": lambda n: sp.Rational((-1) ** n * (2 * n + 4) * (2 * n + 2), f(2 * n + 6)),
        "F": lambda n: sp.Rational((-1) ** (n + 1) * (2 * n + 4) * (2 * n + 2), f(2 * n + 5)),
    }
    for name in "ABCDEF":
        assert all(c == closed[name](n) for n, c in enumerate(taylor_coefficients(name))), name
        for t in (1e-8, 1e-3, 0.5):
            with mp.workdps(200):
                relative = abs(series_value(name, t) / value(name, t) - 1)
                assert relative < mp.mpf(10) ** -60, (name, t)


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--cpp", action="store_true", help="print the C++ series tables")
    parser.add_argument("--csv", metavar="PATH", help="write the reference sweep to PATH")
    args = parser.parse_args()
    if not args.cpp and not args.csv:
        parser.error("nothing to do: give --cpp and/or --csv PATH")
    mp.mp.dps = 60
    self_check()
    if args.cpp:
        print_cpp()
        for name, root in roots().items():
            print(f"// root of {name}: {mp.nstr(root, 20)}")
    if args.csv:
        write_csv(args.csv)
        print(f"wrote {len(sweep_points())} rows to {args.csv}", file=sys.stderr)


if __name__ == "__main__":
    main()
